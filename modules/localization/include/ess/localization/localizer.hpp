#pragma once
// Localization of the Husky (thesis Sec. 2.4, 3.6.2, 5.3.2): ICP-SLAM on the OS0 LiDAR (MRPT ICP
// on point maps, predicted by the wheel odometry), a floor-reflection filter, and AprilTag
// markers fused with the ICP estimate. Pure C++ (Eigen, MRPT types): no LCM, no files, no clock:
// the caller feeds timestamped inputs in order and reads the estimate. It never reads a ground
// truth: RangeImage::sensor_pose_world and CameraImage::camera_pose_world are ignored.

#include "ess/common/params.hpp"
#include "ess/sensors/images.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace ess::localization {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// [localization]: every tuning value of the localizer (declared once, params/robot.ini or the
/// process's file). Mounts come from [robot].
struct LocalizerConfig {
  // The mounts (from [robot]; base frame: x forward, y left, z up, origin on the floor).
  Eigen::Isometry3d base_T_lidar{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d base_T_camera{Eigen::Isometry3d::Identity()};  ///< camera frame: x right, y down, z forward
  // Everything else is declared by declare() with unit, default, range and meaning.
  std::map<std::string, double> values;  ///< placeholder: the implementation replaces it by named fields
};

/// Declares [localization] (and reads the mounts from [robot] through world::RobotConfig).
void declare(params::Schema& s, LocalizerConfig& c);

/// Planar wheel odometry (dead reckoning in the odometry frame, drifts).
struct OdometrySample {
  std::int64_t utime = 0;
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  double v_mps = 0.0, w_radps = 0.0;
};

/// One tag36h11 detection as the detector gives it (camera frame: x right, y down, z forward).
struct MarkerObservation {
  int id = -1;
  Eigen::Isometry3d tag_in_camera{Eigen::Isometry3d::Identity()};
  double reprojection_error_px = 0.0;
  double decision_margin = 0.0;
  int hamming = 0;
};

/// A marker of the marker map (params/markers/): tag frame -> world.
struct MapMarker {
  int id = -1;
  double size_m = 0.16;
  Eigen::Isometry3d pose_world{Eigen::Isometry3d::Identity()};
};

/// The estimate of the base (base_link -> world) with its covariance over x y z roll pitch yaw.
struct Estimate {
  std::int64_t utime = 0;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  Matrix6d covariance{Matrix6d::Identity()};
  bool degenerate = false;                       ///< the last ICP left a direction unconstrained
  Eigen::Vector2d weak_direction{Eigen::Vector2d::Zero()};  ///< world x-y unit vector when degenerate
  std::string source = "init";                   ///< what made it: init | odometry | icp | marker
};

/// Why inputs were rejected, counted (never a crash, never a silent jump).
struct Counters {
  long lidar_scans = 0, lidar_used = 0;
  long rejected_nan = 0, rejected_out_of_order = 0, rejected_repeated = 0, rejected_empty = 0;
  long floor_points_removed = 0;
  long icp_failed = 0, degenerate_scans = 0;
  long markers_accepted = 0, markers_unknown_id = 0, markers_reprojection = 0, markers_distance = 0,
       markers_jump = 0;
};

/// Removes mirror returns from a polished floor: points below floor_z - tolerance (in the world
/// frame given the current pose estimate), keeping the floor itself.
std::vector<Eigen::Vector3f> filterFloorReflections(const std::vector<Eigen::Vector3f>& points_world, double floor_z_m,
                                                    double tolerance_m, long* removed = nullptr);

class Localizer {
 public:
  Localizer(const LocalizerConfig& cfg, std::vector<MapMarker> marker_map, const Eigen::Isometry3d& initial_pose);
  ~Localizer();
  Localizer(Localizer&&) noexcept;
  Localizer& operator=(Localizer&&) noexcept;

  void addOdometry(const OdometrySample& odo);
  /// A LiDAR sweep; returns true when it was used (else a counter says why).
  bool addLidar(const sensors::RangeImage& scan);
  /// The detections of one camera image at `utime`.
  void addMarkers(std::int64_t utime, const std::vector<MarkerObservation>& detections);

  Estimate estimate() const;
  const Counters& counters() const;
  /// The point map (world frame) built so far.
  std::vector<Eigen::Vector3f> mapPoints() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A timestamped pose of a trajectory (TUM: t x y z qx qy qz qw).
struct StampedPose {
  double t_s = 0.0;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
};

/// Absolute and relative trajectory errors of `estimate` against `truth`, matched by time
/// (nearest within max_dt_s), no alignment (both are in the hall frame).
struct TrajectoryErrors {
  int matched = 0;
  double ate_xy_rmse_m = 0, ate_xy_max_m = 0, ate_z_rmse_m = 0, ate_yaw_rmse_deg = 0, ate_yaw_max_deg = 0;
  double rpe_xy_rmse_m = 0, rpe_yaw_rmse_deg = 0;  ///< over `rpe_delta_m` of travelled path
  std::vector<double> along_path_m, error_xy_m, error_yaw_deg;  ///< per matched pose (Fig. 4.5)
};
TrajectoryErrors compareTrajectories(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& truth,
                                     double max_dt_s = 0.02, double rpe_delta_m = 1.0);

}  // namespace ess::localization
