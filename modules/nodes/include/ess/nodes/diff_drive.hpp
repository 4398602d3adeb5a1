#pragma once
// The simulated differential-drive base (Husky): MRPT's CVehicleSimul_DiffDriven behind a pimpl,
// with velocity and acceleration limits and a collision check against the hall. Pure: no LCM, no
// files, no clock (the caller passes dt).

#include "ess/world/footprint.hpp"
#include "ess/world/scene.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ess::nodes {

/// Where the robot may not be: the hall's walls and pillars and the objects' footprints.
class CollisionMap {
 public:
  CollisionMap() = default;
  /// From a scene: hall interior, pillars, every object's x-y footprint whose bottom is below
  /// `max_obstacle_z_m` (objects hanging higher do not block the base).
  static CollisionMap fromScene(const world::Scene& scene, double max_obstacle_z_m = 0.8);
  /// An open rectangle (for tests).
  static CollisionMap box(double x_min_m, double x_max_m, double y_min_m, double y_max_m);
  void addPolygon(const world::Polygon2& convex, const std::string& name);

  /// Empty when a disc of `radius_m` at `xy` is free; else what it hits ("wall", "pillar 3", the
  /// object's name).
  std::string collision(const Eigen::Vector2d& xy, double radius_m) const;
  /// The same for the base's rectangle (`length_m` along its heading, `width_m` across) centred
  /// at pose (x, y, yaw).
  std::string collision(const Eigen::Vector3d& pose, double length_m, double width_m) const;

 private:
  double x_min_ = -1e9, x_max_ = 1e9, y_min_ = -1e9, y_max_ = 1e9;
  std::vector<world::Polygon2> polys_;
  std::vector<std::string> names_;
};

struct DiffDriveConfig {
  double max_v_mps = 1.0;          ///< |v| limit (Husky: 1.0 m/s)
  double max_w_radps = 2.0;        ///< |w| limit
  double max_acc_mps2 = 3.0;       ///< linear acceleration limit
  double max_wacc_radps2 = 6.0;    ///< angular acceleration limit
  double robot_radius_m = 0.45;    ///< collision disc (when robot_length_m or robot_width_m is 0)
  double robot_length_m = 0;       ///< collision rectangle centred on the base: along its heading ([robot] footprint_length_m)
  double robot_width_m = 0;        ///< and across ([robot] footprint_width_m); 0: the disc
  double wheel_base_m = 0.555;     ///< track width, for the wheel travel
  bool odometry_errors = true;     ///< wheel odometry drifts (below); the ground truth never
  double odo_scale_error = 0.005;  ///< relative error of the travelled distance (wheel radius)
  double odo_yaw_scale_error = 0.01;  ///< relative error of the turned angle (track width)
  double odo_xy_std_mps = 0.005;   ///< white noise on the distance, m per sqrt(s) while moving
  double odo_yaw_bias_radps = 1e-4;   ///< yaw bias while moving, rad/s
  double odo_yaw_std_radps = 0.002;   ///< white noise on the yaw, rad per sqrt(s) while moving
  std::uint64_t seed = 1;          ///< of the odometry errors
  // Wheel slip (seeded events): while accelerating or turning hard, a wheel may slip: it turns
  // (and reports) more than it travels over the floor. The true motion is unchanged; only the
  // odometry carries the error.
  bool slip = true;                   ///< simulate slip events (with odometry_errors only)
  double slip_min_acc_mps2 = 1.0;     ///< |linear acceleration| from which a slip may start
  double slip_min_w_radps = 0.3;      ///< or |yaw rate| from which a slip may start
  double slip_rate_hz = 0.5;          ///< events per second while a condition holds (Poisson)
  double slip_duration_s = 0.3;       ///< length of one event
  double slip_max_fraction = 0.15;    ///< per event, the slipping wheel's reported travel exceeds its true one by U(0, this) of it
  /// Throws std::invalid_argument naming the bad field.
  void checkValid() const;
};

/// A state of the base.
struct BaseState {
  double time_s = 0.0;
  Eigen::Vector3d gt_pose{Eigen::Vector3d::Zero()};    ///< x, y, yaw (world)
  Eigen::Vector3d odo_pose{Eigen::Vector3d::Zero()};   ///< x, y, yaw (odometry, drifts)
  double v_mps = 0.0, w_radps = 0.0;                   ///< actual
  double left_m = 0.0, right_m = 0.0;                  ///< cumulative wheel travel (odometry)
  bool collided = false;
  std::string collision;                               ///< what it hit
  bool slipping = false;                               ///< a slip event is on (simulation only)
  long slip_events = 0;                                ///< slip events so far
};

class DiffDriveBase {
 public:
  DiffDriveBase(const DiffDriveConfig& cfg, CollisionMap map, const Eigen::Vector3d& start_pose);
  ~DiffDriveBase();
  DiffDriveBase(const DiffDriveBase&) = delete;
  DiffDriveBase& operator=(const DiffDriveBase&) = delete;

  /// The desired velocities (clamped to the limits). While collided, a command that would move
  /// the disc deeper is ignored (v = w = 0); one leading out clears the collision.
  void command(double v_mps, double w_radps);
  /// Advances `dt_s`: ramps (v, w) toward the command at the acceleration limits, keeping their
  /// ratio (the curvature) while ramping, integrates (MRPT), and stops at the last free pose on a
  /// collision.
  void step(double dt_s);
  const BaseState& state() const { return state_; }
  /// Continues a saved run (a respawned base): the odometry, the wheel travel and the time driven
  /// of `saved` (the true pose is the constructor's start pose).
  void restore(const BaseState& saved);
  bool moving(double eps = 1e-3) const { return std::abs(state_.v_mps) > eps || std::abs(state_.w_radps) > eps; }
  const DiffDriveConfig& config() const { return cfg_; }
  /// An obstacle appears in the hall (the fault "block"): collided with from the next step on.
  void addObstacle(const world::Polygon2& convex, const std::string& name) { map_.addPolygon(convex, name); }

 private:
  /// A slip event: starts one (seeded) while accelerating or turning hard, and while one is on
  /// turns the true step (ds, dyaw) into what the wheels report.
  void slipStep(double dt_s, double acc_mps2, double w_radps, double& ds_m, double& dyaw_rad);

  struct Impl;
  std::unique_ptr<Impl> impl_;
  /// What the base would hit at `pose` (its rectangle, or its disc): empty when free.
  std::string hits(const Eigen::Vector3d& pose) const;
  DiffDriveConfig cfg_;
  CollisionMap map_;
  BaseState state_;
  double cmd_v_ = 0.0, cmd_w_ = 0.0;
  double t0_s_ = 0.0;  ///< state_.time_s when MRPT's clock was 0 (restore())
  double slip_left_s_ = 0.0;      ///< time left of the current slip event
  double slip_fraction_ = 0.0;    ///< its extra reported travel (relative)
  int slip_wheel_ = 0;            ///< 0 left, 1 right
};

}  // namespace ess::nodes
