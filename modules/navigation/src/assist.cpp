#include "ess/navigation/assist.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ess::navigation {

void AssistConfig::checkValid() const {
  if (!(align_start_deg > align_stop_deg && align_stop_deg > 0 && align_start_deg < 180))
    throw std::invalid_argument("assist: need 0 < align_stop_deg < align_start_deg < 180");
  if (!(turn_rate_radps > 0) || !(backup_speed_mps > 0) || !(backup_distance_m > 0) || !(zero_wait_s >= 0) || !(clearance_m >= 0) ||
      !(half_length_m > 0) || !(half_width_m > 0) || max_backups < 0 || !(final_approach_m >= 0) || !(final_speed_mps > 0))
    throw std::invalid_argument("assist: turn_rate_radps, backup_speed_mps, backup_distance_m, half_length_m, half_width_m must be > 0");
}

TurnAssist::TurnAssist(const AssistConfig& cfg) : cfg_(cfg) { cfg_.checkValid(); }

void TurnAssist::reset() {
  mode_ = AssistMode::Mrpt;
  zero_since_s_ = -1;
  backups_ = 0;
}

bool TurnAssist::turnFree(const std::vector<Eigen::Vector2f>& obstacles) const {
  const double r = std::hypot(cfg_.half_length_m, cfg_.half_width_m) + cfg_.clearance_m;
  const float r2 = static_cast<float>(r * r);
  return std::none_of(obstacles.begin(), obstacles.end(), [&](const Eigen::Vector2f& o) { return o.squaredNorm() <= r2; });
}

bool TurnAssist::rearFree(const std::vector<Eigen::Vector2f>& obstacles, double distance_m) const {
  // Behind the rear edge only: a point beside the body stays as near while the robot reverses.
  const double x_max = -cfg_.half_length_m, x_min = x_max - distance_m - cfg_.clearance_m, w = cfg_.half_width_m + cfg_.clearance_m;
  return std::none_of(obstacles.begin(), obstacles.end(),
                      [&](const Eigen::Vector2f& o) { return o.x() < x_max && o.x() >= x_min && std::abs(o.y()) <= w; });
}

bool TurnAssist::wayFree(const std::vector<Eigen::Vector2f>& obstacles, const Eigen::Vector2d& target) const {
  const double d = target.norm();
  if (!(d > 0)) return true;
  const Eigen::Vector2d u = target / d;
  const double w = cfg_.half_width_m + cfg_.clearance_m, x_max = d + cfg_.half_length_m + cfg_.clearance_m;
  return std::none_of(obstacles.begin(), obstacles.end(), [&](const Eigen::Vector2f& o) {
    const double along = u.x() * o.x() + u.y() * o.y(), across = -u.y() * o.x() + u.x() * o.y();
    return along > 0 && along <= x_max && std::abs(across) <= w;
  });
}

AssistStep TurnAssist::step(double time_s, const Eigen::Vector3d& pose, const Eigen::Vector2d& aim, const std::vector<Eigen::Vector2f>& obstacles,
                            double mrpt_v, double mrpt_w, const Eigen::Vector2d& goal) {
  const Eigen::Vector2d here = pose.head<2>();
  // The last metre: straight to the goal when the way is free (turning first where needed).
  const Eigen::Vector2d to_goal = goal - here;
  const double goal_dist = to_goal.norm();
  if (goal_dist <= cfg_.final_approach_m && mode_ != AssistMode::BackingUp) {
    const double c = std::cos(pose.z()), s = std::sin(pose.z());
    const Eigen::Vector2d rel(c * to_goal.x() + s * to_goal.y(), -s * to_goal.x() + c * to_goal.y());
    const double gerr = std::atan2(rel.y(), rel.x());
    const bool turn_needed = std::abs(gerr) > cfg_.align_stop_deg * M_PI / 180;
    if (wayFree(obstacles, rel) && (!turn_needed || turnFree(obstacles))) {
      mode_ = AssistMode::Final;
      zero_since_s_ = -1;
      AssistStep out;
      out.mode = mode_;
      out.w_radps = std::copysign(std::min(cfg_.turn_rate_radps, 1.5 * std::abs(gerr)), gerr);
      if (!turn_needed) out.v_mps = std::min(cfg_.final_speed_mps, std::max(0.1, 0.8 * goal_dist));
      return out;
    }
    if (mode_ == AssistMode::Final) mode_ = AssistMode::Mrpt;
  } else if (mode_ == AssistMode::Final) {
    mode_ = AssistMode::Mrpt;
  }
  const double err = std::remainder(std::atan2(aim.y() - here.y(), aim.x() - here.x()) - pose.z(), 2 * M_PI);
  const double start = cfg_.align_start_deg * M_PI / 180, stop = cfg_.align_stop_deg * M_PI / 180;
  const bool mrpt_idle = mrpt_v == 0 && mrpt_w == 0;
  if (!mrpt_idle) zero_since_s_ = -1;
  else if (zero_since_s_ < 0) zero_since_s_ = time_s;
  const bool waited = mrpt_idle && time_s - zero_since_s_ >= cfg_.zero_wait_s;

  auto tryBackup = [&]() {
    if (backups_ < cfg_.max_backups && rearFree(obstacles, cfg_.backup_distance_m)) {
      mode_ = AssistMode::BackingUp;
      backup_from_ = here;
      ++backups_;
      return true;
    }
    return false;
  };
  if (mode_ == AssistMode::BackingUp) {
    // Until the turn is free, the distance is backed, or the rear closes.
    if (turnFree(obstacles) || (here - backup_from_).norm() >= cfg_.backup_distance_m || !rearFree(obstacles, 0.1))
      mode_ = turnFree(obstacles) && std::abs(err) > stop ? AssistMode::Turning : AssistMode::Mrpt;
  } else if (mode_ == AssistMode::Turning) {
    if (std::abs(err) < stop) mode_ = AssistMode::Mrpt;
    else if (!turnFree(obstacles)) {
      if (!tryBackup()) mode_ = AssistMode::Mrpt;
    }
  } else if (std::abs(err) > start || (waited && std::abs(err) > stop)) {
    if (turnFree(obstacles)) {
      mode_ = AssistMode::Turning;
      ++turns_;
    } else {
      tryBackup();
    }
  } else if (waited && !turnFree(obstacles)) {
    tryBackup();  // facing its way but boxed in: room first
  }
  AssistStep out;
  out.mode = mode_;
  switch (mode_) {
    case AssistMode::Mrpt:
      out.v_mps = mrpt_v;
      out.w_radps = mrpt_w;
      break;
    case AssistMode::Turning:
      out.w_radps = std::copysign(std::min(cfg_.turn_rate_radps, 1.5 * std::abs(err)), err);
      break;
    case AssistMode::BackingUp:
      out.v_mps = -cfg_.backup_speed_mps;
      break;
    case AssistMode::Final: break;  // returned above
  }
  if (mode_ != AssistMode::Mrpt) zero_since_s_ = -1;
  return out;
}

}  // namespace ess::navigation
