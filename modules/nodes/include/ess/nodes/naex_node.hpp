#pragma once
// The Naex-like baseline on the bus (thesis Sec. 2.6, issue #15 item 3): LIDAR_SCAN and
// LOCALIZATION_POSE in; NAV_GOAL / NAV_COMMAND out to ess-nav, NAV_STATUS back. Each LiDAR scan is
// placed at the LOCALIZATION_POSE of its own time (SlamNode answers every scan with the pose at
// that scan's utime; a scan without one is dropped) and the LiDAR mount, never at the scan's
// sensor_position (the simulator's truth): into the node's own traversability grid (the
// frontiers) and into the 2 cm point map (every map_every_n-th scan, returns between
// map_min_range_m and map_max_range_m). Every step_period_s the explorer (ess::naex) decides:
// a frontier goal, a backup when stuck (reverse_s in reverse on CMD_VEL while ess-nav is idle,
// then a goal at the previous checkpoint), a cancel (timeout, its frontier explored, the budget
// spent), the return to the start. It never subscribes to GROUND_TRUTH_POSE.

#include "ess/naex/explorer.hpp"
#include "ess/naex/point_map.hpp"
#include "ess/navigation/grid.hpp"
#include "ess/navigation/planner.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/scan_pose_match.hpp"

#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/nav_status_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>

#include <Eigen/Geometry>

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ess::nodes {

/// [exploration]
struct NaexConfig {
  naex::ExplorerConfig explorer;
  navigation::TraversabilityConfig grid;  ///< the frontiers' grid ([nav]'s settings by default)
  navigation::PlannerConfig planner;      ///< its margin decides which cells the robot can reach
  double map_x_min_m = -10, map_x_max_m = 10, map_y_min_m = -10, map_y_max_m = 10;  ///< the grid's extent (the hall)
  double lidar_height_m = 0.8;            ///< [robot] lidar_height_m
  double map_voxel_m = 0.02;              ///< the point map's voxel (the thesis: 2 cm)
  double map_min_range_m = 0.5;           ///< returns nearer than this are not mapped (the robot)
  double map_max_range_m = 20.0;          ///< nor farther (the OS0 noise grows with range)
  double map_min_z_m = -1000.0;           ///< returns lower than this (world z) are not mapped (the floor; default: everything)
  int map_every_n = 1;                    ///< every n-th placed scan goes into the point map
  /// The frontier grid also takes as Free the Unknown cells each LiDAR column's rays passed over at
  /// floor level: from the sensor to the column's nearest obstacle return (else its farthest floor
  /// return), within the grid's max_range_m (the floor between the rings, and under the robot).
  bool fill_free_columns = true;
  double step_period_s = 0.5;             ///< the explorer decides this often (simulated)
  std::int64_t pose_max_gap_us = 300000;  ///< a scan is placed between two poses at most this far apart (ScanPoseMatch)
  NodeClockConfig clock;
  void checkValid() const;
};

class NaexNode {
 public:
  NaexNode(Bus& bus, NaexConfig cfg, const Eigen::Vector2d& start_xy, WallTime::NowFn wall_now = {});
  NaexNode(const NaexNode&) = delete;
  NaexNode& operator=(const NaexNode&) = delete;
  NodeTime& time() { return *time_; }
  const naex::Explorer& explorer() const { return explorer_; }
  const naex::PointMap& map() const { return map_; }
  const navigation::Grid& grid() const { return grid_; }
  bool done() const { return explorer_.phase() == naex::Phase::Done; }
  std::size_t scansPlaced() const { return placed_; }
  std::size_t scansDropped() const { return dropped_ + match_.dropped(); }
  /// The localization poses received (t_s, x, y, yaw): the trajectory the map was built from.
  struct Stamped {
    double t_s;
    Eigen::Isometry3d pose;
  };
  const std::vector<Stamped>& trajectory() const { return traj_; }
  /// The channels it subscribes to (never GROUND_TRUTH_POSE).
  static std::vector<std::string> channels();

 private:
  void onTick(std::int64_t utime);
  void onStatus(const ess_msgs::nav_status_t& s);
  void place(const ess_msgs::lidar_scan_t& m, const Eigen::Isometry3d& base);

  Bus& bus_;
  NaexConfig cfg_;
  std::unique_ptr<NodeTime> time_;
  naex::Explorer explorer_;
  naex::PointMap map_;
  navigation::Grid grid_;
  navigation::Planner planner_;  ///< its clearance field, kept where the grid changed
  ScanPoseMatch<ess_msgs::lidar_scan_t> match_;
  std::vector<Stamped> traj_;
  std::int64_t next_step_us_ = -1, goal_id_ = 0;
  std::int64_t reverse_until_us_ = -1, next_cmd_us_ = 0;  ///< backing up in reverse until (CMD_VEL)
  double reverse_mps_ = 0;
  std::size_t placed_ = 0, dropped_ = 0;
  std::vector<Eigen::Vector3f> dirs_;  ///< the rays' unit directions (sensor frame) for this layout
  int dirs_rows_ = -1, dirs_cols_ = -1;
  float dirs_az0_ = 0;
  std::vector<float> dirs_el_;
};

}  // namespace ess::nodes
