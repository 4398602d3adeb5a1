#pragma once
// ess-husky's node: the simulated base on the bus. Follows SIM_CLOCK, obeys CMD_VEL (stops when
// commands stop for cmd_timeout_us), publishes GROUND_TRUTH_POSE (simulation only), ODOMETRY
// (with drift) and BASE_STATE (moving, collided and with what) every tick. With a state file it
// keeps its state there (every state_sim_period_s of simulated time, fsync'd every state_period_s
// of wall time and at the end), and a respawned base
// resumes from it: the pose, the odometry and the simulated time of its run, not the start at 0.

#include "ess/nodes/bus.hpp"
#include "ess/nodes/command_arbiter.hpp"
#include "ess/nodes/diff_drive.hpp"

#include <map>
#include <memory>
#include <optional>

namespace ess::nodes {

struct HuskyConfig {
  DiffDriveConfig base;
  Eigen::Vector3d start_pose{Eigen::Vector3d::Zero()};  ///< x, y (m), yaw (rad)
  std::int64_t cmd_timeout_us = 500000;  ///< stop without a command for this long (sim time)
  std::int64_t teleop_priority_us = 1000000;  ///< after a teleop command, others are ignored this long (sim time)
  std::int64_t publish_period_us = 20000;  ///< pose/odometry/state period (sim time; 50 Hz)
  /// Where the state is kept for a respawn ("": nowhere). A file written under another parent
  /// process (another ess-launch run reusing the directory) is not resumed from.
  std::string state_file;
  double state_period_s = 0.5;  ///< wall seconds between durable (fsync'd) writes of state_file
  /// simulated seconds between writes too (atomic, not fsync'd): a fast simulation covers metres
  /// in 0.5 s of wall time, and a base killed then resumed 5 simulated s behind the others (its
  /// clock went back, the localization refused the scans, the navigation saw the robot jump)
  double state_sim_period_s = 0.05;
};

class HuskySim {
 public:
  HuskySim(Bus& bus, const HuskyConfig& cfg, CollisionMap map);
  /// Writes the state file a last time.
  ~HuskySim();
  HuskySim(const HuskySim&) = delete;
  HuskySim& operator=(const HuskySim&) = delete;
  const DiffDriveBase& base() const { return *base_; }
  /// The simulated time the state file resumed from (0: a fresh start): the clock starts there.
  std::int64_t resumeUtime() const { return resume_utime_; }
  bool resumed() const { return resumed_; }
  /// Writes the state file now (atomically); false (logged) when it cannot.
  /// `durable`: fsync'd (every state_period_s of wall time and at the end), else only atomic.
  bool saveState(bool durable = true);
  const SimTime& time() const { return time_; }
  std::size_t collisions() const { return collisions_; }
  /// Commands ignored because the operator's had priority.
  std::size_t commandsOverridden() const { return arbiter_.overridden(); }

 private:
  void onTick(std::int64_t utime, std::int64_t step_us);
  void publishState(std::int64_t utime);
  void resume(const CollisionMap& map);

  Bus& bus_;
  HuskyConfig cfg_;
  std::unique_ptr<DiffDriveBase> base_;
  SimTime time_;
  std::int64_t last_cmd_us_ = -1, cmd_timeout_us_ = 0, last_pub_us_ = -1, seq_ = 0;
  std::string cmd_source_;
  CommandArbiter arbiter_;
  std::map<std::string, NewestOnly> cmd_order_;  ///< per CMD_VEL source: a late command is stale
  bool was_collided_ = false, resumed_ = false;
  std::size_t collisions_ = 0;
  std::int64_t resume_utime_ = 0, state_utime_ = 0, last_save_wall_us_ = 0, last_save_utime_ = 0;
  std::optional<std::vector<FaultConfig::Obstacle>> obstacles_;  ///< the fault "block" ([faults] block)
  std::vector<bool> obstacle_placed_;  ///< each obstacle placed once its time has come
  void placeObstacles(std::int64_t utime);
};

}  // namespace ess::nodes
