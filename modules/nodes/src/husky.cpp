#include "ess/nodes/husky.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/controller_state_t.hpp>

namespace ess::nodes {

HuskySim::HuskySim(Bus& bus, const HuskyConfig& cfg, CollisionMap map)
    : bus_(bus), cfg_(cfg), base_(std::make_unique<DiffDriveBase>(cfg.base, std::move(map), cfg.start_pose)),
      time_(bus, [this](std::int64_t u, std::int64_t s) { onTick(u, s); }) {
  bus_.subscribe<ess_msgs::velocity_cmd_t>(msgs::kCmdVel, [this](const ess_msgs::velocity_cmd_t& m) {
    const auto c = bridge::fromLcm(m);
    base_->command(c->v_mps, c->w_radps);
    last_cmd_us_ = time_.started() ? time_.nowUs() : 0;
    cmd_timeout_us_ = c->timeout_us > 0 ? c->timeout_us : cfg_.cmd_timeout_us;
    cmd_source_ = c->source;
  });
}

void HuskySim::onTick(std::int64_t utime, std::int64_t step_us) {
  if (last_cmd_us_ >= 0 && utime - last_cmd_us_ > cmd_timeout_us_) {
    base_->command(0.0, 0.0);
    last_cmd_us_ = -1;
  }
  if (step_us > 0 && step_us < 10'000'000) base_->step(static_cast<double>(step_us) * 1e-6);
  const bool hit = base_->state().collided;
  if (hit && !was_collided_) {
    ++collisions_;
    ess::log::warn(bus_.process(), ": collision with ", base_->state().collision, " at (", base_->state().gt_pose.x(), ", ",
                   base_->state().gt_pose.y(), "): stopped");
    last_cmd_us_ = -1;
  }
  if (last_pub_us_ < 0 || utime - last_pub_us_ >= cfg_.publish_period_us || hit != was_collided_) publishState(utime);
  was_collided_ = hit;
}

void HuskySim::publishState(std::int64_t utime) {
  last_pub_us_ = utime;
  const BaseState& s = base_->state();
  bridge::PoseWithCov gt;
  gt.utime = utime;
  gt.child_frame = "base_link";
  gt.pose = bridge::fromPlanar(s.gt_pose.x(), s.gt_pose.y(), s.gt_pose.z());
  bus_.publish(msgs::kGroundTruthPose, bridge::toLcm(gt));

  bridge::WheelOdometry o;
  o.utime = utime;
  o.seq = seq_++;
  o.x_m = s.odo_pose.x();
  o.y_m = s.odo_pose.y();
  o.yaw_rad = s.odo_pose.z();
  o.v_mps = s.v_mps;
  o.w_radps = s.w_radps;
  o.left_m = s.left_m;
  o.right_m = s.right_m;
  // Drift grows with the time driven: sigma^2 per second as configured.
  const double t = s.time_s;
  o.covariance(0, 0) = o.covariance(1, 1) = cfg_.base.odo_xy_std_mps * cfg_.base.odo_xy_std_mps * t;
  o.covariance(2, 2) = cfg_.base.odo_yaw_std_radps * cfg_.base.odo_yaw_std_radps * t;
  bus_.publish(msgs::kOdometry, bridge::toLcm(o));

  ess_msgs::controller_state_t c;
  c.version = c.kVersion;
  c.utime = utime;
  c.mode = last_cmd_us_ >= 0 ? (cmd_source_ == "teleop" ? c.MODE_TELEOP : c.MODE_AUTO) : c.MODE_IDLE;
  c.estop = false;
  c.collided = s.collided;
  c.moving = base_->moving();
  c.v_mps = s.v_mps;
  c.w_radps = s.w_radps;
  c.detail = s.collided ? "collision with " + s.collision : "";
  bus_.publish(msgs::kBaseState, c);
}

}  // namespace ess::nodes
