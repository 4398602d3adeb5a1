#include "ess/navigation/progress.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::navigation {

void ProgressConfig::checkValid() const {
  if (!(stuck_time_s > 0) || !(progress_m > 0) || !(checkpoint_spacing_m > 0) || min_cmd_v_mps < 0 || min_cmd_w_radps < 0 ||
      max_checkpoints == 0)
    throw std::invalid_argument("progress: stuck_time_s, progress_m, checkpoint_spacing_m, max_checkpoints must be > 0");
}

ProgressMonitor::ProgressMonitor(const ProgressConfig& cfg) : cfg_(cfg) { cfg_.checkValid(); }

void ProgressMonitor::reset(double time_s, const Eigen::Vector2d& position, double distance_to_goal_m) {
  stuck_ = false;
  have_ = true;
  since_s_ = time_s;
  best_dist_ = distance_to_goal_m;
  anchor_ = position;
  last_pos_ = position;
  if (!have_cp_) {
    checkpoints_.push_front(position);
    last_cp_ = position;
    have_cp_ = true;
  }
}

bool ProgressMonitor::update(double time_s, const Eigen::Vector2d& position, double distance_to_goal_m, double cmd_v, double cmd_w) {
  if (!have_) reset(time_s, position, distance_to_goal_m);
  driven_since_cp_ += (position - last_pos_).norm();
  last_pos_ = position;
  const bool progressed = distance_to_goal_m < best_dist_ - cfg_.progress_m || (position - anchor_).norm() > cfg_.progress_m;
  const bool commanding = std::abs(cmd_v) > cfg_.min_cmd_v_mps || std::abs(cmd_w) > cfg_.min_cmd_w_radps;
  if (progressed) {
    best_dist_ = std::min(best_dist_, distance_to_goal_m);
    anchor_ = position;
    since_s_ = time_s;
    // A place the robot moved freely through is a safe checkpoint.
    if (driven_since_cp_ >= cfg_.checkpoint_spacing_m) {
      checkpoints_.push_front(position);
      if (checkpoints_.size() > cfg_.max_checkpoints) checkpoints_.pop_back();
      last_cp_ = position;
      driven_since_cp_ = 0;
    }
  } else if (!commanding) {
    since_s_ = time_s;  // standing still on purpose is not being stuck
  }
  if (time_s - since_s_ > cfg_.stuck_time_s) stuck_ = true;
  return stuck_;
}

double ProgressMonitor::stalledFor(double time_s) const { return have_ ? time_s - since_s_ : 0.0; }

std::optional<Eigen::Vector2d> ProgressMonitor::checkpoint(const Eigen::Vector2d& from, double min_distance_m) const {
  for (const auto& c : checkpoints_)
    if ((c - from).norm() >= min_distance_m) return c;
  return std::nullopt;
}

}  // namespace ess::navigation
