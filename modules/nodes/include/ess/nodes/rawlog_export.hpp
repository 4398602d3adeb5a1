#pragma once
// One OS0 sweep as the 2D scan a planar laser at the LiDAR would give (ess-slam export-rawlog --2d,
// the icp-slam baseline of the benchmarks).
#include "ess/io/rawlog_io.hpp"
#include "ess/sensors/images.hpp"

#include <Eigen/Geometry>

namespace ess::nodes {

/// Per azimuth (`rays` + 1 rays over 360 deg from -pi) the nearest horizontal distance of the
/// returns whose height above the floor (LiDAR mount + point z) lies in [min_z_m, max_z_m]. The
/// scan's sensor_pose_world (truth) is not used: the mount is `base_T_lidar`.
io::RawlogLaser planarScanOf(const sensors::RangeImage& scan, const Eigen::Isometry3d& base_T_lidar, double min_z_m = 0.2,
                             double max_z_m = 2.0, int rays = 1024);

}  // namespace ess::nodes
