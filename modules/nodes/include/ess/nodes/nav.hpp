#pragma once
// ess-nav's node (issue #14): LOCALIZATION_POSE and LIDAR_SCAN in, CMD_VEL and NAV_STATUS out.
// The LiDAR's points (sensor frame) are placed with the localization pose of the sweep's own time
// (ScanPoseMatch: it comes after the sweep) and the mount height (never with
// lidar_scan_t.sensor_position, which is the simulator's truth) into the global traversability
// grid; a NAV_GOAL is checked (inside the map, not in an obstacle, none active, a
// fresh pose), planned (A* with the obstacle cost) and confirmed ACTIVE, then followed by MRPT's
// reactive navigation (with navigation::TurnAssist: a turn on the spot toward a waypoint far off
// the heading, backing up when boxed in) until REACHED, or FAILED with a reason (unreachable, blocked, timeout,
// stuck, or moving for approach_timeout_s without coming closer along the path: with the first
// safe checkpoint). NAV_COMMAND cancels or clears the map. Without a
// LOCALIZATION_POSE for stale_pose_us the base is stopped (zero CMD_VEL) and the goal holds:
// never motion on stale data. It never reads GROUND_TRUTH_POSE.

#include "ess/navigation/assist.hpp"
#include "ess/navigation/grid.hpp"
#include "ess/navigation/planner.hpp"
#include "ess/navigation/progress.hpp"
#include "ess/navigation/reactive.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/scan_pose_match.hpp"

#include <ess_msgs/nav_status_t.hpp>

#include <Eigen/Geometry>

#include <memory>
#include <optional>

namespace ess::nodes {

struct NavConfig {
  navigation::TraversabilityConfig grid;
  navigation::PlannerConfig planner;
  navigation::ReactiveConfig reactive;
  navigation::ProgressConfig progress;
  /// Turns on the spot and backing up around MRPT (its rectangle is the reactive footprint's).
  navigation::AssistConfig assist;
  double map_x_min_m = -10, map_x_max_m = 10, map_y_min_m = -10, map_y_max_m = 10;  ///< the grid's extent (the hall)
  double lidar_height_m = 0.8;                 ///< the LiDAR above base_link ([robot] lidar_height_m)
  std::int64_t stale_pose_us = 500000;         ///< no LOCALIZATION_POSE for this long: stop
  std::int64_t control_period_us = 100000;     ///< the reactive step's period (sim time)
  std::int64_t replan_period_us = 1000000;     ///< the path is checked against the map this often
  double goal_timeout_s = 300;                 ///< a goal not reached in this long FAILS (timeout)
  /// The distance to go along the path not shorter by progress_m for this long: FAILED (stuck:
  /// the robot moves but does not come closer, e.g. circling).
  double approach_timeout_s = 60;
  std::int64_t cmd_timeout_us = 300000;        ///< CMD_VEL's dead-man
  double default_tolerance_m = 0.3;            ///< when the goal's tolerance_m is 0
  /// A goal that comes before the map holds this many LiDAR sweeps (a navigation that just
  /// started: after a respawn or a --resume) is not judged yet, neither accepted nor refused: no
  /// status, so the controller sends it again after its retry_s. A map of one sweep had called a
  /// resumed goal "inside an obstacle" that 295 sweeps had cleared.
  int min_map_sweeps = 0;
  double status_period_s = 0.5;                ///< NAV_STATUS while active
  /// Where the time comes from ([clock] source): SIM_CLOCK or the steady clock (the field).
  NodeClockConfig clock;
  void checkValid() const;
};

class NavNode {
 public:
  /// `wall_now`: the clock read when cfg.clock is the wall clock (default the steady clock; tests).
  NavNode(Bus& bus, NavConfig cfg, WallTime::NowFn wall_now = {});
  ~NavNode();
  NavNode(const NavNode&) = delete;
  NavNode& operator=(const NavNode&) = delete;
  const navigation::Grid& grid() const { return grid_; }
  /// The node's clock (the process's loop polls it).
  NodeTime& time() { return *time_; }
  bool active() const { return goal_.has_value(); }
  std::size_t scansUsed() const { return scans_used_; }
  /// LiDAR sweeps dropped: their LOCALIZATION_POSE did not come.
  std::size_t scansDropped() const { return match_.dropped(); }
  std::size_t commands() const { return commands_; }
  /// The last path planned (world frame).
  const std::vector<Eigen::Vector2d>& path() const { return path_; }
  const navigation::ProgressMonitor& progress() const { return progress_; }
  const navigation::ReactiveFollower& follower() const { return follower_; }
  const navigation::TurnAssist& assist() const { return assist_; }
  /// The distance from `xy` to the goal along the last path (to its nearest point, then along it).
  double distanceToGo(const Eigen::Vector2d& xy) const;

 private:
  struct Goal {
    std::int64_t id = 0;
    Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
    double tolerance_m = 0.3;
    double start_s = 0;
  };
  void onTick(std::int64_t utime);
  void onGoal(const ess_msgs::nav_goal_t& g);
  void placeScan(const ess_msgs::lidar_scan_t& m, const Eigen::Isometry3d& base);
  bool poseFresh() const;
  double nowS() const;
  void publishStatus(std::int64_t goal_id, std::int8_t state, std::int8_t reason, const std::string& msg, double dist,
                     const std::optional<Eigen::Vector2d>& checkpoint = std::nullopt);
  void finish(std::int8_t state, std::int8_t reason, const std::string& msg);
  void sendCmd(double v, double w);
  bool pathBlocked() const;
  void setPath(std::vector<Eigen::Vector2d> path, double t);
  Eigen::Vector2d aim(const Eigen::Vector2d& here) const;

  Bus& bus_;
  NavConfig cfg_;
  std::unique_ptr<NodeTime> time_;
  navigation::Grid grid_;
  navigation::Planner planner_;  ///< keeps the clearance field, updated where the map changes
  navigation::ReactiveFollower follower_;
  navigation::ProgressMonitor progress_;
  navigation::TurnAssist assist_;
  std::optional<Eigen::Isometry3d> pose_;
  std::int64_t pose_rx_us_ = -1;
  double v_ = 0, w_ = 0;
  NewestOnly pose_order_, base_order_;  ///< late LOCALIZATION_POSE / BASE_STATE are stale
  std::optional<Goal> goal_;
  std::vector<Eigen::Vector2d> path_;
  std::vector<double> to_go_;  ///< path_[k]'s distance to the path's end along it
  double best_to_go_ = 0, best_to_go_s_ = 0;
  std::vector<Eigen::Vector2f> obstacles_;  ///< the reactive step's input, reused
  std::int64_t next_control_us_ = -1, next_replan_us_ = -1, next_status_us_ = -1;
  bool holding_ = false;
  ScanPoseMatch<ess_msgs::lidar_scan_t> match_;  ///< each sweep with the pose of its own time
  std::size_t scans_used_ = 0, commands_ = 0;
};

}  // namespace ess::nodes
