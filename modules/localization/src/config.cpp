#include "ess/localization/localizer.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::localization {

void declare(params::Schema& s, LocalizerConfig& c) {
  using namespace params;
  s.section("localization",
            "The localizer (ess-slam; docs/localization.md): planar ICP-SLAM on the OS0 with MRPT's CICP, predicted by "
            "the wheel odometry, AprilTag markers fused in an EKF on SE(2) (x, y, yaw; the floor is flat, Sec. 3.6.2, "
            "so z, roll and pitch are reported fixed). Mounts from [robot].");
  s.number("min_range_m", c.min_range_m, "m", nonNegative(), "LiDAR returns closer than this are dropped (the robot)");
  s.number("max_range_m", c.max_range_m, "m", positive(), "LiDAR returns farther than this are dropped");
  s.number("floor_z_m", c.floor_z_m, "m", any(), "height of the floor in the base frame");
  s.number("floor_tolerance_m", c.floor_tolerance_m, "m", positive(),
           "points lower than floor_z_m minus this are mirror returns of a polished floor (Sec. 5.2) and removed");
  s.number("band_min_z_m", c.band_min_z_m, "m", any(), "lowest base-frame height of the points the planar ICP uses");
  s.number("band_max_z_m", c.band_max_z_m, "m", any(), "highest base-frame height of the points the planar ICP uses");
  s.number("band_vertical_tolerance_m", c.band_vertical_tolerance_m, "m", nonNegative(),
           "a band point is used only on a vertical surface: when the LiDAR's return one elevation row up or down in its "
           "column lies within this of it horizontally (walls, sides of equipment); sloped and horizontal surfaces, whose "
           "projection to the plane moves with the viewpoint, are dropped (a point with no return above or below is kept); 0: off");
  s.number("voxel_m", c.voxel_m, "m", positive(), "planar voxel of a scan's points (one centroid per cell) before ICP");
  s.number("map_voxel_m", c.map_voxel_m, "m", positive(), "planar voxel of the ICP map (one point per cell)");
  s.number("map_cloud_voxel_m", c.map_cloud_voxel_m, "m", positive(), "voxel of the 3D map cloud written as the map");
  s.number("submap_radius_m", c.submap_radius_m, "m", positive(),
           "the ICP aligns a scan to the map points within this of the last keyframe (the submap, rebuilt at keyframes; "
           "keep it above max_range_m + keyframe_distance_m)");
  s.integer("icp_max_iterations", c.icp_max_iterations, "count", 1, 1000, "ICP iterations (MRPT CICP maxIterations)");
  s.number("icp_threshold_m", c.icp_threshold_m, "m", positive(), "initial ICP pairing distance (thresholdDist)");
  s.number("icp_threshold_deg", c.icp_threshold_deg, "deg", nonNegative(),
           "initial ICP pairing distance per radian of bearing (thresholdAng)");
  s.number("icp_alfa", c.icp_alfa, "factor", between(0.01, 0.99), "ICP threshold decay at each convergence (ALFA)");
  s.number("icp_smallest_threshold_m", c.icp_smallest_threshold_m, "m", positive(),
           "ICP stops when the pairing distance shrinks below this (smallestThresholdDist)");
  s.integer("icp_decimation", c.icp_decimation, "count", 1, 100, "pair every n-th scan point (corresponding_points_decimation)");
  s.number("icp_min_goodness", c.icp_min_goodness, "fraction", fraction(),
           "an ICP pairing fewer than this fraction of the scan points failed (the odometry prediction stays)");
  s.number("icp_max_correction_m", c.icp_max_correction_m, "m", positive(),
           "an ICP result farther than this from the odometry prediction failed");
  s.number("icp_max_correction_deg", c.icp_max_correction_deg, "deg", positive(),
           "an ICP result turned more than this from the odometry prediction failed");
  s.number("icp_sigma_m", c.icp_sigma_m, "m", positive(), "per-point residual sigma in the ICP's information matrix");
  s.number("icp_effective_points", c.icp_effective_points, "count", positive(),
           "pairings counted as independent in the ICP's information (its covariance scale)");
  s.integer("icp_normal_neighbours", c.icp_normal_neighbours, "count", 3, 50, "map neighbours fitting a pairing's normal");
  s.number("keyframe_distance_m", c.keyframe_distance_m, "m", positive(),
           "a scan joins the map when the base moved this far since the last keyframe");
  s.number("keyframe_angle_deg", c.keyframe_angle_deg, "deg", positive(), "or turned this much");
  s.boolean("loop_closure", c.loop_closure,
            "close loops: a pose graph over the keyframes (MRPT CNetworkOfPoses2DInf, optimize_graph_spa_levmarq) with "
            "ICP edges to old keyframes; the map is rebuilt from the corrected keyframes");
  s.number("loop_radius_m", c.loop_radius_m, "m", positive(), "an old keyframe this close to a new one is a loop candidate");
  s.number("loop_min_path_m", c.loop_min_path_m, "m", positive(),
           "path travelled since a keyframe before it can close a loop (else it is the recent past)");
  s.integer("loop_min_keyframes_between", c.loop_min_keyframes_between, "count", 1, 100000,
            "keyframes between two loop-closure attempts (bounds their cost)");
  s.number("loop_min_goodness", c.loop_min_goodness, "fraction", fraction(),
           "fraction of a keyframe's points the loop ICP must pair for the loop to count");
  s.number("loop_min_correction_m", c.loop_min_correction_m, "m", nonNegative(),
           "a loop whose residual against the graph is smaller is recorded but needs no optimisation");
  s.number("loop_max_correction_m", c.loop_max_correction_m, "m", positive(),
           "a loop alignment moving the keyframe farther than this from its estimate is rejected");
  s.number("loop_sequential_sigma_m", c.loop_sequential_sigma_m, "m", positive(),
           "sigma (per axis) of the relative pose of consecutive keyframes in the pose graph");
  s.number("loop_sequential_sigma_deg", c.loop_sequential_sigma_deg, "deg", positive(), "its yaw sigma");
  s.number("degeneracy_ratio", c.degeneracy_ratio, "ratio", fraction(),
           "smallest / largest eigenvalue of the ICP's x-y information below which its weak direction is "
           "unconstrained: the update along it keeps the odometry (and markers)");
  s.number("odom_sigma_xy_per_sqrt_m", c.odom_sigma_xy_per_sqrt_m, "m/sqrt(m)", nonNegative(),
           "wheel odometry x-y sigma after 1 m travelled (variance grows with the distance)");
  s.number("odom_sigma_yaw_per_sqrt_rad_deg", c.odom_sigma_yaw_per_sqrt_rad_deg, "deg/sqrt(rad)", nonNegative(),
           "wheel odometry yaw sigma after turning 1 rad");
  s.number("odom_sigma_yaw_per_sqrt_m_deg", c.odom_sigma_yaw_per_sqrt_m_deg, "deg/sqrt(m)", nonNegative(),
           "wheel odometry yaw sigma after 1 m travelled");
  s.number("odom_max_speed_mps", c.odom_max_speed_mps, "m/s", positive(),
           "an odometry increment faster than this is a rejected jump");
  s.number("marker_max_distance_m", c.marker_max_distance_m, "m", positive(), "markers detected farther are rejected");
  s.number("marker_max_reprojection_px", c.marker_max_reprojection_px, "px", positive(),
           "markers with a larger reprojection error are rejected");
  s.integer("marker_max_hamming", c.marker_max_hamming, "bits", 0, 3, "markers decoded with more corrected bits are rejected");
  s.number("marker_max_height_error_m", c.marker_max_height_error_m, "m", positive(),
           "a marker whose measured height differs this much from the map's is rejected (pose error)");
  s.number("marker_max_tilt_deg", c.marker_max_tilt_deg, "deg", positive(),
           "a marker whose implied base pose is tilted more than this is rejected (pose error)");
  s.number("marker_gate_chi2", c.marker_gate_chi2, "chi^2", positive(),
           "Mahalanobis^2 gate of a marker's pose against the estimate and both covariances (3 dof; 16.27 = 99.9 %)");
  s.number("marker_sigma_xy_m", c.marker_sigma_xy_m, "m", positive(),
           "sigma of a tag's measured x-y position in the base frame at 0 m (the EKF's measurement: tag x, y, base yaw)");
  s.number("marker_sigma_xy_per_m", c.marker_sigma_xy_per_m, "m/m", nonNegative(), "its growth per m to the tag");
  s.number("marker_sigma_yaw_deg", c.marker_sigma_yaw_deg, "deg", positive(), "sigma of the base yaw a tag's orientation implies, at 0 m");
  s.number("marker_sigma_yaw_per_m_deg", c.marker_sigma_yaw_per_m_deg, "deg/m", nonNegative(), "its growth per m to the tag");
  s.number("fixed_sigma_z_m", c.fixed_sigma_z_m, "m", positive(), "sigma reported for z (fixed on the flat floor)");
  s.number("fixed_sigma_tilt_deg", c.fixed_sigma_tilt_deg, "deg", positive(),
           "sigma reported for roll and pitch (fixed at 0 on the flat floor)");
  s.number("initial_sigma_xy_m", c.initial_sigma_xy_m, "m", positive(), "x-y sigma of the initial pose");
  s.number("initial_sigma_yaw_deg", c.initial_sigma_yaw_deg, "deg", positive(), "yaw sigma of the initial pose");
  s.check([&c] {
    if (c.max_range_m <= c.min_range_m) throw std::invalid_argument("max_range_m must exceed min_range_m");
    if (c.band_max_z_m <= c.band_min_z_m) throw std::invalid_argument("band_max_z_m must exceed band_min_z_m");
    if (c.band_min_z_m <= c.floor_z_m + c.floor_tolerance_m)
      throw std::invalid_argument("band_min_z_m must lie above floor_z_m + floor_tolerance_m (the floor is no wall)");
  });
}

void setMounts(LocalizerConfig& c, const world::RobotConfig& robot) {
  c.base_T_lidar = Eigen::Isometry3d::Identity();
  c.base_T_lidar.translation() = Eigen::Vector3d(robot.lidar_x_m, robot.lidar_y_m, robot.lidar_height_m);
}

void setCameraMount(LocalizerConfig& c, double x_m, double y_m, double z_m, double pitch_deg) {
  // Camera axes in the base frame: z (forward) = +x, x (right) = -y, y (down) = -z; then pitch.
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  c.base_T_camera = Eigen::Isometry3d::Identity();
  c.base_T_camera.linear() = Eigen::AngleAxisd(pitch_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix() * R;
  c.base_T_camera.translation() = Eigen::Vector3d(x_m, y_m, z_m);
}

}  // namespace ess::localization
