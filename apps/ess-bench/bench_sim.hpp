#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// One simulated terrestrial scan (0.1 deg, 360 x 300 deg: 3600 x 1501 rays, 0.6-60 m, BLK360
/// noise) on the default factory's mesh with Embree on one core, from a free point near the hall
/// centre at z = 1 m. Keys terrestrial_scan.*: seconds, rays, rays/s, hits, BVH build time, and
/// OctoMap castRay on every 50th of the same rays (factory voxelised at 0.1 m) extrapolated to the
/// whole scan (octomap_castray_s_estimated) with the ratio to Embree.
Json benchTerrestrialScan(const std::string& source_dir);
/// OS0-128 scans (2048 x 128 rays, 0.3-50 m, OS0 noise) with Embree on one core over 20 free
/// positions along an aisle of the default factory. Keys lidar_render.*: scans/s, rays/s.
Json benchLidarScan(const std::string& source_dir);
}  // namespace ess::bench
