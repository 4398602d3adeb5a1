#pragma once
// ess-husky's node: the simulated base on the bus. Follows SIM_CLOCK, obeys CMD_VEL (stops when
// commands stop for cmd_timeout_us), publishes GROUND_TRUTH_POSE (simulation only), ODOMETRY
// (with drift) and BASE_STATE (moving, collided and with what) every tick.

#include "ess/nodes/bus.hpp"
#include "ess/nodes/diff_drive.hpp"

#include <memory>

namespace ess::nodes {

struct HuskyConfig {
  DiffDriveConfig base;
  Eigen::Vector3d start_pose{Eigen::Vector3d::Zero()};  ///< x, y (m), yaw (rad)
  std::int64_t cmd_timeout_us = 500000;  ///< stop without a command for this long (sim time)
  std::int64_t publish_period_us = 20000;  ///< pose/odometry/state period (sim time; 50 Hz)
};

class HuskySim {
 public:
  HuskySim(Bus& bus, const HuskyConfig& cfg, CollisionMap map);
  const DiffDriveBase& base() const { return *base_; }
  const SimTime& time() const { return time_; }
  std::size_t collisions() const { return collisions_; }

 private:
  void onTick(std::int64_t utime, std::int64_t step_us);
  void publishState(std::int64_t utime);

  Bus& bus_;
  HuskyConfig cfg_;
  std::unique_ptr<DiffDriveBase> base_;
  SimTime time_;
  std::int64_t last_cmd_us_ = -1, cmd_timeout_us_ = 0, last_pub_us_ = -1, seq_ = 0;
  std::string cmd_source_;
  bool was_collided_ = false;
  std::size_t collisions_ = 0;
};

}  // namespace ess::nodes
