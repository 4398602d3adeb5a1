#include "ess/nodes/diff_drive.hpp"

#include <mrpt/kinematics/CVehicleSimul_DiffDriven.h>
#include "ess/common/rng.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ess::nodes {
namespace {

double pointSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

bool insideConvex(const Eigen::Vector2d& p, const world::Polygon2& poly) {
  if (poly.size() < 3) return false;
  int sign = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
    const double c = (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
    const int s = c > 0 ? 1 : (c < 0 ? -1 : 0);
    if (s == 0) continue;
    if (sign == 0) sign = s;
    else if (s != sign) return false;
  }
  return true;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

CollisionMap CollisionMap::fromScene(const world::Scene& scene, double max_obstacle_z_m) {
  CollisionMap m = box(scene.hall.x_min_m, scene.hall.x_max_m, scene.hall.y_min_m, scene.hall.y_max_m);
  const double h = 0.5 * scene.hall.pillar_size_m;
  for (std::size_t i = 0; i < scene.hall.pillars.size(); ++i) {
    const auto& c = scene.hall.pillars[i];
    m.addPolygon({c + Eigen::Vector2d(-h, -h), c + Eigen::Vector2d(h, -h), c + Eigen::Vector2d(h, h), c + Eigen::Vector2d(-h, h)},
                 "pillar " + std::to_string(i));
  }
  for (const auto& o : scene.objects)
    if (o.bounds.min.z() < max_obstacle_z_m) m.addPolygon(o.footprint, o.name);
  return m;
}

CollisionMap CollisionMap::box(double x_min_m, double x_max_m, double y_min_m, double y_max_m) {
  CollisionMap m;
  m.x_min_ = x_min_m;
  m.x_max_ = x_max_m;
  m.y_min_ = y_min_m;
  m.y_max_ = y_max_m;
  return m;
}

void CollisionMap::addPolygon(const world::Polygon2& convex, const std::string& name) {
  polys_.push_back(convex);
  names_.push_back(name);
}

std::string CollisionMap::collision(const Eigen::Vector2d& p, double r) const {
  if (p.x() - r < x_min_ || p.x() + r > x_max_ || p.y() - r < y_min_ || p.y() + r > y_max_) return "wall";
  for (std::size_t i = 0; i < polys_.size(); ++i) {
    const auto& poly = polys_[i];
    if (poly.empty()) continue;
    if (insideConvex(p, poly)) return names_[i];
    for (std::size_t k = 0; k < poly.size(); ++k)
      if (pointSegment(p, poly[k], poly[(k + 1) % poly.size()]) < r) return names_[i];
  }
  return {};
}

std::string CollisionMap::collision(const Eigen::Vector3d& pose, double length_m, double width_m) const {
  const Eigen::Vector2d c = pose.head<2>(), ax(std::cos(pose.z()), std::sin(pose.z())), ay(-ax.y(), ax.x());
  const double hl = 0.5 * length_m, hw = 0.5 * width_m;
  const world::Polygon2 rect{c + hl * ax + hw * ay, c - hl * ax + hw * ay, c - hl * ax - hw * ay, c + hl * ax - hw * ay};
  for (const auto& q : rect)
    if (q.x() < x_min_ || q.x() > x_max_ || q.y() < y_min_ || q.y() > y_max_) return "wall";
  for (std::size_t i = 0; i < polys_.size(); ++i)
    if (!polys_[i].empty() && world::convexOverlap(rect, polys_[i])) return names_[i];
  return {};
}

void DiffDriveConfig::checkValid() const {
  auto pos = [](double v, const char* n) {
    if (!(v > 0) || !std::isfinite(v)) throw std::invalid_argument(std::string("DiffDriveConfig: ") + n + " must be positive");
  };
  pos(max_v_mps, "max_v_mps");
  pos(max_w_radps, "max_w_radps");
  pos(max_acc_mps2, "max_acc_mps2");
  pos(max_wacc_radps2, "max_wacc_radps2");
  pos(robot_radius_m, "robot_radius_m");
  pos(wheel_base_m, "wheel_base_m");
  if (odo_xy_std_mps < 0 || odo_yaw_std_radps < 0 || !std::isfinite(odo_scale_error) || !std::isfinite(odo_yaw_scale_error)) throw std::invalid_argument("DiffDriveConfig: negative odometry sigma");
  if (!(slip_min_acc_mps2 >= 0) || !(slip_min_w_radps >= 0) || !(slip_rate_hz >= 0) || !(slip_duration_s >= 0) ||
      !(slip_max_fraction >= 0 && slip_max_fraction <= 1))
    throw std::invalid_argument("DiffDriveConfig: slip_* must be non-negative (slip_max_fraction at most 1)");
}

struct DiffDriveBase::Impl {
  mrpt::kinematics::CVehicleSimul_DiffDriven sim;
  Rng rng{1};
  Rng slip_rng{1};  ///< its own stream: slip on or off leaves the other odometry noise as it was
};

DiffDriveBase::DiffDriveBase(const DiffDriveConfig& cfg, CollisionMap map, const Eigen::Vector3d& start)
    : impl_(std::make_unique<Impl>()), cfg_(cfg), map_(std::move(map)) {
  cfg_.checkValid();
  if (auto c = hits(start); !c.empty())
    throw std::invalid_argument("DiffDriveBase: the start pose collides with " + c);
  auto& s = impl_->sim;
  s.setDelayModelParams(0.0, 0.0);  // our own acceleration ramp, MRPT integrates exactly
  s.setCurrentGTPose(mrpt::math::TPose2D(start.x(), start.y(), start.z()));
  s.setCurrentOdometricPose(mrpt::math::TPose2D(start.x(), start.y(), start.z()));
  s.setOdometryErrors(false);  // drift is ours (seeded, scaled by dt): MRPT's is per firmware step
  impl_->rng = Rng(cfg_.seed);
  impl_->slip_rng = Rng(cfg_.seed ^ 0x5eed51f0ull);
  state_.gt_pose = start;
  state_.odo_pose = start;
}

DiffDriveBase::~DiffDriveBase() = default;

void DiffDriveBase::restore(const BaseState& saved) {
  state_.odo_pose = saved.odo_pose;
  state_.left_m = saved.left_m;
  state_.right_m = saved.right_m;
  const double elapsed = state_.time_s - t0_s_;  // MRPT's clock
  state_.time_s = saved.time_s;
  t0_s_ = saved.time_s - elapsed;
}

void DiffDriveBase::command(double v, double w) {
  if (!std::isfinite(v) || !std::isfinite(w)) v = w = 0.0;
  cmd_v_ = std::clamp(v, -cfg_.max_v_mps, cfg_.max_v_mps);
  cmd_w_ = std::clamp(w, -cfg_.max_w_radps, cfg_.max_w_radps);
}

std::string DiffDriveBase::hits(const Eigen::Vector3d& pose) const {
  if (cfg_.robot_length_m > 0 && cfg_.robot_width_m > 0) return map_.collision(pose, cfg_.robot_length_m, cfg_.robot_width_m);
  return map_.collision(Eigen::Vector2d(pose.head<2>()), cfg_.robot_radius_m);
}

void DiffDriveBase::step(double dt) {
  if (!(dt > 0)) return;
  double tv = cmd_v_, tw = cmd_w_;
  if (state_.collided) {
    // The base stands at its last free pose. A command is obeyed again once it leads away from
    // the obstacle (turning in place always does: the disc does not turn into anything).
    const double yaw = state_.gt_pose.z();
    Eigen::Vector3d probe = state_.gt_pose;
    if (tv != 0.0) probe.head<2>() += 0.05 * (tv >= 0 ? 1.0 : -1.0) * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    if (tw != 0.0) probe.z() += 0.05 * (tw >= 0 ? 1.0 : -1.0);  // a rectangle's corners may turn into it
    if ((tv != 0.0 || tw != 0.0) && !hits(probe).empty()) tv = tw = 0.0;
    if (tv != 0.0 || tw != 0.0) {
      state_.collided = false;
      state_.collision.clear();
    }
  }
  // Ramp: the largest fraction of the change the acceleration limits allow, applied to both so
  // that the curvature is that of the command.
  const double dv = tv - state_.v_mps, dw = tw - state_.w_radps;
  double k = 1.0;
  if (std::abs(dv) > cfg_.max_acc_mps2 * dt) k = std::min(k, cfg_.max_acc_mps2 * dt / std::abs(dv));
  if (std::abs(dw) > cfg_.max_wacc_radps2 * dt) k = std::min(k, cfg_.max_wacc_radps2 * dt / std::abs(dw));
  const double v0 = state_.v_mps, w0 = state_.w_radps;
  const double v1 = v0 + k * dv, w1 = w0 + k * dw;
  // Integrate with the mean velocity over the step (exact for a linear ramp of (v, w) on a
  // straight line, and on an arc when the ratio is constant).
  auto& s = impl_->sim;
  const auto gt0 = s.getCurrentGTPose();
  s.movementCommand(0.5 * (v0 + v1), 0.5 * (w0 + w1));
  // MRPT runs whole firmware periods (0.5 ms) and overshoots each call: aim at the absolute
  // time so that the error does not accumulate (it stays below one period).
  const double adv = state_.time_s - t0_s_ + dt - s.getTime();
  if (adv > 0) s.simulateOneTimeStep(adv);
  const auto gt1 = s.getCurrentGTPose();
  if (auto c = hits({gt1.x, gt1.y, gt1.phi}); !c.empty()) {
    s.setCurrentGTPose(gt0);
    s.movementCommand(0.0, 0.0);
    state_.v_mps = state_.w_radps = 0.0;
    state_.collided = true;
    state_.collision = c;
    cmd_v_ = cmd_w_ = 0.0;
  } else {
    state_.v_mps = v1;
    state_.w_radps = w1;
    // Wheel odometry: the true motion over the step seen through a wheel-scale error (bias)
    // and white noise (sigma per sqrt(s)), integrated by dead reckoning.
    const double dyaw_true = std::atan2(std::sin(gt1.phi - gt0.phi), std::cos(gt1.phi - gt0.phi));
    const double ds_true = std::hypot(gt1.x - gt0.x, gt1.y - gt0.y) * ((v0 + v1) >= 0 ? 1.0 : -1.0);
    double ds = ds_true, dyaw = dyaw_true;
    if (cfg_.odometry_errors && cfg_.slip) slipStep(dt, (v1 - v0) / dt, 0.5 * (w0 + w1), ds, dyaw);
    if (cfg_.odometry_errors) {
      auto& rng = impl_->rng;
      ds = ds * (1.0 + cfg_.odo_scale_error) + cfg_.odo_xy_std_mps * std::sqrt(dt) * rng.normal() * (std::abs(ds_true) > 0 ? 1.0 : 0.0);
      dyaw = dyaw * (1.0 + cfg_.odo_yaw_scale_error) + cfg_.odo_yaw_bias_radps * dt * (std::abs(ds_true) + std::abs(dyaw_true) > 0 ? 1.0 : 0.0) +
             cfg_.odo_yaw_std_radps * std::sqrt(dt) * rng.normal() * (std::abs(ds_true) + std::abs(dyaw_true) > 0 ? 1.0 : 0.0);
    }
    const double mid = state_.odo_pose.z() + 0.5 * dyaw;
    state_.odo_pose.x() += ds * std::cos(mid);
    state_.odo_pose.y() += ds * std::sin(mid);
    state_.odo_pose.z() = wrap(state_.odo_pose.z() + dyaw);
    state_.left_m += ds - 0.5 * cfg_.wheel_base_m * dyaw;
    state_.right_m += ds + 0.5 * cfg_.wheel_base_m * dyaw;
  }
  state_.time_s += dt;
  const auto g = s.getCurrentGTPose();
  state_.gt_pose = Eigen::Vector3d(g.x, g.y, g.phi);
}

void DiffDriveBase::slipStep(double dt, double acc_mps2, double w_radps, double& ds, double& dyaw) {
  auto& rng = impl_->slip_rng;
  // One draw per step whatever happens, so that the event times depend on the time only.
  const double u = rng.uniform(), frac = rng.uniform(0.0, cfg_.slip_max_fraction);
  const int wheel = rng.uniform() < 0.5 ? 0 : 1;
  if (slip_left_s_ <= 0.0) {
    const bool hard = std::abs(acc_mps2) >= cfg_.slip_min_acc_mps2 || std::abs(w_radps) >= cfg_.slip_min_w_radps;
    if (hard && u < 1.0 - std::exp(-cfg_.slip_rate_hz * dt)) {
      slip_left_s_ = cfg_.slip_duration_s;
      slip_fraction_ = frac;
      slip_wheel_ = wheel;
      ++state_.slip_events;
    }
  }
  state_.slipping = slip_left_s_ > 0.0;
  if (!state_.slipping) return;
  slip_left_s_ -= dt;
  // The wheels' true travel; the slipping one reports (1 + fraction) of its own.
  double left = ds - 0.5 * cfg_.wheel_base_m * dyaw, right = ds + 0.5 * cfg_.wheel_base_m * dyaw;
  (slip_wheel_ == 0 ? left : right) *= 1.0 + slip_fraction_;
  ds = 0.5 * (left + right);
  dyaw = (right - left) / cfg_.wheel_base_m;
}

}  // namespace ess::nodes
