#pragma once
// Simulated drives for the localizer (tests, the `slam` benchmark, rawlog export): the true base
// poses along a path at the Husky's speed, the OS0 scans rendered with Embree on demand, a
// seeded drifting wheel odometry, and marker detections synthesised geometrically from a marker
// map, the true camera pose and seeded noise. Pure computation: no files, no clock, no LCM.
//
// The truth (Drive::truth, the scans' sensor_pose_world) is for simulation and evaluation; the
// localizer is fed only what a robot has (odometry, range images, detections).

#include "ess/localization/localizer.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace ess::slamdrive {

struct DriveConfig {
  double speed_mps = 1.0;          ///< m/s along straight segments (Husky <= 1 m/s)
  double turn_radps = 0.5;         ///< rad/s turning in place at the path's corners
  double lidar_hz = 10.0;          ///< LiDAR sweeps per second (OS0: 10 Hz)
  double odom_hz = 50.0;           ///< odometry samples per second
  double camera_hz = 5.0;          ///< camera images (marker detections) per second; 0: none
  std::int64_t start_utime = 1'000'000;  ///< utime of the first sample
  // Wheel odometry errors (seeded): systematic scale errors and a yaw-rate bias plus noise.
  double odom_scale_error = 0.01;        ///< relative error of the travelled distance
  double odom_yaw_scale_error = 0.005;   ///< relative error of the turned angle
  double odom_yaw_bias_degps = 0.05;     ///< deg/s yaw-rate bias while moving
  double odom_noise_v = 0.01;            ///< relative noise of each speed sample
  double odom_noise_w_degps = 0.2;       ///< deg/s noise of each yaw-rate sample
  // Camera (synthetic detections).
  Eigen::Isometry3d base_T_camera{Eigen::Isometry3d::Identity()};  ///< camera (x right, y down, z forward) -> base
  double camera_hfov_deg = 90.0, camera_vfov_deg = 70.0;
  double camera_max_range_m = 8.0;       ///< m: tags farther are not detected
  double camera_max_incidence_deg = 65.0;  ///< deg: tags seen more obliquely are not detected
  double tag_sigma_m = 0.003;            ///< m: tag position noise at 1 m (grows with the distance)
  double tag_sigma_deg = 0.3;            ///< deg: tag orientation noise
  std::uint64_t seed = 1;
};

/// A camera frame's detections.
struct CameraFrame {
  std::int64_t utime = 0;
  std::vector<localization::MarkerObservation> detections;
};

/// A drive: what happened (truth) and what the robot measured.
struct Drive {
  std::vector<localization::StampedPose> truth;       ///< base -> world at every odometry sample
  std::vector<localization::OdometrySample> odometry; ///< the drifting wheel odometry
  std::vector<std::int64_t> scan_utimes;               ///< LiDAR sweep times
  std::vector<Eigen::Isometry3d> scan_truth;           ///< true base pose at each sweep
  std::vector<CameraFrame> camera;                     ///< detections (empty when camera_hz = 0 or no markers)
  double length_m = 0.0;                               ///< path length driven
  /// The true base pose at `utime` (interpolated).
  Eigen::Isometry3d truthAt(std::int64_t utime) const;
};

/// The camera mount of the simulated Husky (0.3 m ahead, 0.6 m up, looking forward).
Eigen::Isometry3d defaultCameraMount();

/// Drives the polyline `waypoints` (x, y; floor frame), turning in place at each corner
/// (first heading: toward the second waypoint). Markers: the map the detections come from
/// (occlusion by the scene is checked when `scene` is given).
Drive simulateDrive(const std::vector<Eigen::Vector2d>& waypoints, const DriveConfig& cfg,
                    const std::vector<localization::MapMarker>& markers, const sim::MeshScene* scene);

/// Renders the scans of a drive on demand (the OS0 at the true sensor pose).
class ScanRenderer {
 public:
  ScanRenderer(const sim::MeshScene& scene, const sim::ScanSpec& spec, const Eigen::Isometry3d& base_T_lidar,
               bool noise, std::uint64_t seed);
  /// Sweep `i` of `drive` into `out` (utime, seq, ranges; sensor_pose_world = the truth).
  void render(const Drive& drive, std::size_t i, sensors::RangeImage& out);
  std::size_t lastMirrorReturns() const { return lidar_.lastMirrorReturns(); }

 private:
  sensors::EmbreeLidar lidar_;
  Eigen::Isometry3d base_T_lidar_;
};

/// Options of a localizer run over a drive.
struct RunOptions {
  bool use_markers = true;
  /// Called on each scan before the localizer sees it (e.g. a test overwriting sensor_pose_world).
  std::function<void(sensors::RangeImage&)> tamper;
  /// Called just before / after the localizer takes scan `i` (e.g. a benchmark's timer).
  std::function<void(std::size_t)> before_scan;
  std::function<void(std::size_t, const localization::Estimate&)> after_scan;
};

/// The result of a run: the estimate at every scan, matched against the truth.
struct RunResult {
  std::vector<localization::StampedPose> estimate, truth, odometry_only;
  localization::Counters counters;
  localization::TrajectoryErrors errors, odometry_errors;
  long degenerate_scans = 0;
};

/// Feeds the drive's odometry, scans and (optionally) detections in time order to `loc` and
/// compares its estimates with the truth. The odometry-only baseline is the dead reckoning
/// started at the true initial pose.
RunResult runLocalizer(const Drive& drive, ScanRenderer& renderer, localization::Localizer& loc,
                       const RunOptions& opt = {});

}  // namespace ess::slamdrive
