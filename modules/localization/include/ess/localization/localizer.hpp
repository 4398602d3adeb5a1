#pragma once
// Localization of the Husky (thesis Sec. 2.4, 3.6.2, 5.3.2): ICP-SLAM on the OS0 LiDAR (MRPT ICP
// on point maps, predicted by the wheel odometry), a floor-reflection filter, and AprilTag
// markers fused with the ICP estimate. Pure C++ (Eigen, MRPT types): no LCM, no files, no clock:
// the caller feeds timestamped inputs in order and reads the estimate. It never reads a ground
// truth: RangeImage::sensor_pose_world and CameraImage::camera_pose_world are ignored.
//
// The estimate is SE(2) (x, y, yaw) on the flat floor (Sec. 3.6.2: the hall's floor is flat, the
// base cannot roll or pitch on it): z, roll and pitch are reported as the fixed values 0 (the base
// frame's origin is on the floor) with a tiny fixed variance (LocalizerConfig::fixed_sigma_*).
// docs/localization.md gives the frames, the filter and every parameter.

#include "ess/common/params.hpp"
#include "ess/sensors/images.hpp"
#include "ess/world/robot.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace ess::localization {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// [localization]: every tuning value of the localizer (declared once, params/robot.ini). Mounts
/// come from [robot] (setMounts) and the camera's from the renderer's / robot's configuration.
struct LocalizerConfig {
  // The mounts (base frame: x forward, y left, z up, origin on the floor under the base centre).
  Eigen::Isometry3d base_T_lidar{Eigen::Isometry3d::Identity()};   ///< LiDAR frame (x forward, z up) -> base
  Eigen::Isometry3d base_T_camera{Eigen::Isometry3d::Identity()};  ///< camera frame: x right, y down, z forward -> base

  // Scan preparation.
  double min_range_m = 0.5;          ///< m: closer returns are dropped (the robot itself)
  double max_range_m = 20.0;         ///< m: farther returns are dropped (noise, speed)
  double floor_z_m = 0.0;            ///< m: the floor's height in the base frame (the hall's floor)
  double floor_tolerance_m = 0.05;   ///< m: points below floor_z_m - this are mirror returns
  double band_min_z_m = 0.25;        ///< m: lowest base-frame height used by the planar ICP
  double band_max_z_m = 3.0;         ///< m: highest base-frame height used by the planar ICP
  double band_vertical_tolerance_m = 0.03;  ///< m: a band point is used where a column neighbour lies within this horizontally (vertical surfaces); 0: off
  double voxel_m = 0.05;             ///< m: planar voxel of the scan points given to the ICP
  double map_voxel_m = 0.05;         ///< m: planar voxel of the ICP map (one point per cell)
  double map_cloud_voxel_m = 0.10;   ///< m: voxel of the 3D map cloud (mapPoints)
  double submap_radius_m = 25.0;     ///< m: the ICP runs against the map points within this of the last keyframe
  // ICP (MRPT CICP, classic, point maps).
  int icp_max_iterations = 20;               ///< iterations per threshold level
  double icp_threshold_m = 0.25;             ///< m: initial pairing distance
  double icp_threshold_deg = 2.0;            ///< deg: initial pairing angular distance term
  double icp_alfa = 0.5;                     ///< threshold decay at each convergence
  double icp_smallest_threshold_m = 0.05;    ///< m: stop when the pairing distance shrinks below
  int icp_decimation = 5;                    ///< pairing every n-th scan point
  double icp_min_goodness = 0.4;             ///< fraction of paired points below which the ICP failed
  double icp_max_correction_m = 0.5;         ///< m: an ICP correction larger than this is a failure
  double icp_max_correction_deg = 5.0;       ///< deg: same, in yaw
  double icp_sigma_m = 0.02;                 ///< m: per-point residual sigma of the information matrix
  double icp_effective_points = 100;         ///< points assumed independent (scales the information)
  int icp_normal_neighbours = 6;             ///< map neighbours for a pairing's normal
  // Keyframes of the map.
  double keyframe_distance_m = 0.5;  ///< m: insert the scan when the base moved this far since the last keyframe
  double keyframe_angle_deg = 10.0;  ///< deg: or turned this much
  // Loop closure: a pose graph over the keyframes (MRPT CNetworkOfPoses2DInf, optimised by
  // mrpt::graphslam::optimize_graph_spa_levmarq), the map rebuilt from the corrected keyframes.
  bool loop_closure = true;                 ///< close loops at all
  double loop_radius_m = 3.0;               ///< m: an old keyframe this close is a loop candidate
  double loop_min_path_m = 20.0;            ///< m: travelled since that keyframe (else it is the recent past)
  int loop_min_keyframes_between = 10;      ///< keyframes between two closure attempts
  double loop_min_goodness = 0.6;           ///< fraction of paired points for a loop alignment to count
  double loop_min_correction_m = 0.005;     ///< m: a loop whose residual is smaller needs no optimisation
  double loop_max_correction_m = 0.3;       ///< m: a loop alignment moving farther than this is rejected
  double loop_sequential_sigma_m = 0.005;   ///< m: sigma of the relative pose of consecutive keyframes (per axis)
  double loop_sequential_sigma_deg = 0.05;  ///< deg: its yaw sigma
  // Degeneracy.
  double degeneracy_ratio = 0.02;    ///< smallest / largest eigenvalue of the x-y information below which a direction is unconstrained
  // Odometry model (prediction noise).
  // Random walks: the variance grows with the distance travelled / the angle turned.
  double odom_sigma_xy_per_sqrt_m = 0.05;       ///< m/sqrt(m): x-y sigma after 1 m travelled
  double odom_sigma_yaw_per_sqrt_rad_deg = 3.0; ///< deg/sqrt(rad): yaw sigma after turning 1 rad
  double odom_sigma_yaw_per_sqrt_m_deg = 0.5;   ///< deg/sqrt(m): yaw sigma after 1 m travelled
  double odom_max_speed_mps = 5.0;        ///< m/s: an odometry increment faster than this is rejected
  // Markers.
  double marker_max_distance_m = 8.0;       ///< m: detections farther away are rejected
  double marker_max_reprojection_px = 2.0;  ///< px: detections with a larger reprojection error are rejected
  int marker_max_hamming = 1;               ///< bits corrected: more is rejected (as reprojection)
  double marker_max_height_error_m = 0.15;  ///< m: the tag's measured height must match the map's
  double marker_max_tilt_deg = 10.0;        ///< deg: the base pose the tag implies must be level (roll, pitch)
  double marker_gate_chi2 = 16.27;          ///< Mahalanobis^2 gate of the jump test (3 dof, 99.9 %)
  double marker_sigma_xy_m = 0.005;         ///< m: sigma of the tag's x-y position (base frame) at 0 m
  double marker_sigma_xy_per_m = 0.004;     ///< m of sigma per m of distance to the tag
  double marker_sigma_yaw_deg = 1.0;        ///< deg: sigma of the base yaw the tag's orientation implies, at 0 m
  double marker_sigma_yaw_per_m_deg = 0.5;  ///< deg of sigma per m of distance to the tag
  // Reported fixed values (SE(2) estimate).
  double fixed_sigma_z_m = 0.001;           ///< m: variance reported for z (fixed at the floor)
  double fixed_sigma_tilt_deg = 0.05;       ///< deg: variance reported for roll and pitch (fixed at 0)
  double initial_sigma_xy_m = 0.01;         ///< m: sigma of the initial pose
  double initial_sigma_yaw_deg = 0.2;       ///< deg: sigma of the initial yaw
};

/// Declares [localization] (every member but the mounts).
void declare(params::Schema& s, LocalizerConfig& c);

/// Sets base_T_lidar from [robot] (lidar_x_m, lidar_y_m, lidar_height_m; the LiDAR's axes are the
/// base's).
void setMounts(LocalizerConfig& c, const world::RobotConfig& robot);
/// Sets base_T_camera for a camera at (x, y, z) in the base frame looking along the base's +x,
/// pitched down by pitch_deg (the renderer's [camera]; render::forwardCamera's convention).
void setCameraMount(LocalizerConfig& c, double x_m, double y_m, double z_m, double pitch_deg);

/// Planar wheel odometry (dead reckoning in the odometry frame, drifts).
struct OdometrySample {
  std::int64_t utime = 0;
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  double v_mps = 0.0, w_radps = 0.0;
};

/// One tag36h11 detection as the detector gives it (camera frame: x right, y down, z forward).
/// tag_in_camera is AprilTag's tag frame (x right, y down, z INTO the tag as one faces it), i.e.
/// the marker frame of params/markers (z out of the face, y up) turned by 180 deg about x.
struct MarkerObservation {
  int id = -1;
  Eigen::Isometry3d tag_in_camera{Eigen::Isometry3d::Identity()};
  double reprojection_error_px = 0.0;
  double decision_margin = 0.0;
  int hamming = 0;
};

/// A marker of the marker map (params/markers/): marker frame (z out of the face, y up) -> world.
struct MapMarker {
  int id = -1;
  double size_m = 0.16;
  Eigen::Isometry3d pose_world{Eigen::Isometry3d::Identity()};
};

/// The estimate of the base (base_link -> world) with its covariance over x y z roll pitch yaw
/// (m^2, rad^2). z, roll and pitch are the fixed floor values (see the file comment).
struct Estimate {
  std::int64_t utime = 0;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  Matrix6d covariance{Matrix6d::Identity()};
  bool degenerate = false;                       ///< the last ICP left a direction unconstrained
  Eigen::Vector2d weak_direction{Eigen::Vector2d::Zero()};  ///< world x-y unit vector when degenerate
  std::string source = "init";                   ///< what made it: init | odometry | icp | marker
  double x_m = 0, y_m = 0, yaw_rad = 0;          ///< the SE(2) state
  double icp_goodness = 0;                       ///< the last ICP's fraction of paired points
  double degeneracy_ratio = 1;                   ///< the last ICP's smallest / largest x-y information eigenvalue
};

/// Why inputs were rejected, counted (never a crash, never a silent jump).
struct Counters {
  long lidar_scans = 0, lidar_used = 0;
  long rejected_nan = 0, rejected_out_of_order = 0, rejected_repeated = 0, rejected_empty = 0;
  long rejected_malformed = 0;     ///< a range image whose sizes do not agree
  long nan_ranges = 0;             ///< non-finite ranges (no return) skipped in used scans
  long floor_points_removed = 0;   ///< mirror returns below the floor
  long floor_points_kept = 0;      ///< returns on the floor itself (within the tolerance)
  long band_points_not_vertical = 0;  ///< band points dropped as not on a vertical surface (band_vertical_tolerance_m)
  long icp_failed = 0, degenerate_scans = 0, keyframes = 0;
  long loop_attempts = 0, loops_accepted = 0, loop_optimisations = 0;  ///< loop closure (pose graph)
  long odometry_used = 0;
  long rejected_odometry_jump = 0;  ///< an odometry increment faster than odom_max_speed_mps
  long markers_accepted = 0, markers_unknown_id = 0, markers_reprojection = 0, markers_distance = 0,
       markers_jump = 0;
  long markers_pose_error = 0;     ///< the implied base pose is off the floor or tilted
};

/// Removes mirror returns from a polished floor: points below floor_z - tolerance (in the frame
/// the points are given in, z up), keeping the floor itself. `removed` / `kept_floor` (optional)
/// receive how many points were removed and how many lie on the floor (|z - floor_z| <= tolerance).
std::vector<Eigen::Vector3f> filterFloorReflections(const std::vector<Eigen::Vector3f>& points, double floor_z_m,
                                                    double tolerance_m, long* removed = nullptr,
                                                    long* kept_floor = nullptr);

class Localizer {
 public:
  Localizer(const LocalizerConfig& cfg, std::vector<MapMarker> marker_map, const Eigen::Isometry3d& initial_pose);
  ~Localizer();
  Localizer(Localizer&&) noexcept;
  Localizer& operator=(Localizer&&) noexcept;
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  void addOdometry(const OdometrySample& odo);
  /// A LiDAR sweep; returns true when it was used (else a counter says why).
  bool addLidar(const sensors::RangeImage& scan);
  /// The detections of one camera image at `utime`.
  void addMarkers(std::int64_t utime, const std::vector<MarkerObservation>& detections);

  Estimate estimate() const;
  const Counters& counters() const;
  /// The point map (world frame) built so far.
  std::vector<Eigen::Vector3f> mapPoints() const;
  /// The planar ICP map (world frame, one point per map_voxel_m cell, in a stable order): what a
  /// restarted localizer is seeded with.
  std::vector<Eigen::Vector2f> planarMap() const;
  /// Seeds the planar map with `points` (world frame: an earlier planarMap() of this run), so
  /// that the next scans align to the map already built instead of starting a new one at the
  /// initial pose (whose error they would then keep). The seeded points stay through loop
  /// closures (a fixed layer); the 3D cloud (map.ply) holds only what is seen from now on.
  void seedPlanarMap(const std::vector<Eigen::Vector2f>& points);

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
