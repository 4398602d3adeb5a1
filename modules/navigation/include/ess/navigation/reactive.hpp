#pragma once
// Path following by MRPT's reactive navigation (mrpt::nav::CReactiveNavigationSystem, PTGs in
// TP-space) behind a pimpl: the global path's waypoints go to MRPT's waypoint navigator, and each
// step() hands it plain inputs through a CRobot2NavInterface implemented over them (the pose, the
// velocity, the obstacles around the robot, the time) and returns the velocity command it chose.
// The PTGs are the Husky's: a 0.99 x 0.67 m rectangle, 1 m/s, differential drive (circular arcs
// forward and the "alpha" trajectories). Their collision grids are computed in
// memory, never cached in a file.

#include "ess/navigation/grid.hpp"

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

namespace ess::navigation {

struct ReactiveConfig {
  double footprint_length_m = 0.99;  ///< the Husky's length (x)
  double footprint_width_m = 0.67;   ///< and width (y), centred on the base frame
  /// Widens the rectangle on both sides for the collision checks: the simulated base collides as
  /// a disc of [robot] footprint_radius_m (0.45 m), wider than the Husky's half width (0.335 m).
  double footprint_margin_m = 0.12;
  double max_v_mps = 1.0;            ///< forward speed limit
  double max_w_degps = 60.0;         ///< turn-rate limit
  double ref_distance_m = 4.0;       ///< obstacles farther than this are not considered (D_max)
  double ptg_resolution_m = 0.05;    ///< the PTGs' collision-grid cell
  int num_paths = 61;                ///< trajectories per PTG
  double waypoint_spacing_m = 1.0;   ///< the global path is sampled at this spacing
  double goal_tolerance_m = 0.3;     ///< default distance at which the goal counts as reached
  /// MRPT's exact clearance diagram (evaluate_clearance): off, since nothing reads it and it cost
  /// most of the step; on only as the benchmark's baseline (the previous setting). Not a parameter.
  bool evaluate_clearance = false;
  /// Throws std::invalid_argument naming the bad field.
  void checkValid() const;
};

/// What the robot interface reads in one step.
struct ReactiveInput {
  double time_s = 0.0;                      ///< the caller's clock (simulated time)
  Eigen::Vector3d pose{Eigen::Vector3d::Zero()};  ///< x, y (m), yaw (rad): the localization estimate
  double v_mps = 0.0, w_radps = 0.0;        ///< the measured velocity (robot frame)
  std::vector<Eigen::Vector2f> obstacles;   ///< obstacle points in the robot frame (m)
};

enum class ReactiveState { Idle, Navigating, Reached, Failed };

struct ReactiveOutput {
  double v_mps = 0.0, w_radps = 0.0;  ///< the command (0, 0 when stopped)
  ReactiveState state = ReactiveState::Idle;
  std::string error;                  ///< MRPT's reason when Failed
  bool blocked = false;               ///< MRPT saw the way or the target blocked this step
};

class ReactiveFollower {
 public:
  explicit ReactiveFollower(const ReactiveConfig& cfg);
  ~ReactiveFollower();
  ReactiveFollower(const ReactiveFollower&) = delete;
  ReactiveFollower& operator=(const ReactiveFollower&) = delete;

  /// Follows `path` (world frame, from the robot's position to the goal); the last waypoint is
  /// reached within `tolerance_m` (<= 0: the config's).
  void follow(const std::vector<Eigen::Vector2d>& path, double tolerance_m = 0);
  /// Stops following (the next step commands 0, 0).
  void cancel();
  /// One navigation step with `in`.
  ReactiveOutput step(const ReactiveInput& in);
  ReactiveState state() const;
  const ReactiveConfig& config() const { return cfg_; }
  /// The waypoints handed to MRPT by the last follow().
  const std::vector<Eigen::Vector2d>& waypoints() const { return waypoints_; }
  /// The index in waypoints() of the waypoint MRPT drives to now (-1: none).
  int currentWaypoint() const;

 private:
  struct Impl;
  ReactiveConfig cfg_;
  std::unique_ptr<Impl> impl_;
  std::vector<Eigen::Vector2d> waypoints_;
};

/// The obstacle points for the reactive step: the obstacle cells of `grid` within `radius_m` of
/// `pose` (x, y, yaw), in the robot frame, into `out` (cleared first; its storage is reused from
/// step to step). Only the cells on an obstacle's boundary are kept (one of their 4 neighbours is
/// not an obstacle): the robot cannot reach an interior cell without touching a boundary cell
/// first (the grid's cell, 0.1 m, is finer than the robot), so the collision checks are the same
/// with a fraction of the points.
void obstaclesAround(const Grid& grid, const Eigen::Vector3d& pose, double radius_m, std::vector<Eigen::Vector2f>& out);

/// The path sampled every `spacing_m` (its end kept).
std::vector<Eigen::Vector2d> sampleWaypoints(const std::vector<Eigen::Vector2d>& path, double spacing_m);

}  // namespace ess::navigation
