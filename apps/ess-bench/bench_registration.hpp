#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// Scan registration (issue #13) on the demo's scans: the 'nine' disturbed factory (seed 1) scanned
/// at the 25 SPs of the demo mission (0.1-deg terrestrial scans at 1 m with [scanner.terrestrial]'s
/// default effects: pointing error, grazing and dark losses, mixed pixels; Embree, in memory: the
/// setup, not timed), each scan's pose disturbed by the offline pose-error model's defaults (x-y
/// sigma 3 cm, z 1 cm, yaw 0.5 deg, roll/pitch 0.05 deg; seeded). Keys registration.*: seconds
/// (preparing the 25 pyramids + registering them, target 60; the reading of files is not in it),
/// prepare_s, register_s, scans, registered, links, links_ok/weak/failed/degenerate,
/// pose_error_mm_median, pose_error_mm_max (targets 2, 5), yaw_error_deg_max (target 0.01),
/// angle_error_deg_max, estimated_pose_error_mm_median (before), peak_rss_mb. Then the baselines
/// on the same pairs (the first pcl_pairs links, the same 5 cm clouds, from the same estimated
/// relative pose): pcl_icp_s, pcl_gicp_s beside project_link_s (the project's link registration
/// of those pairs, single-threaded), and their relative-pose errors against the truth
/// (*_link_error_mm_median). Then the installation check of the merged scans at the registered
/// poses and at the estimated ones: check_registered.* and check_unregistered.* (accuracy@0.02,
/// sensitivity@0.02, median_xy_error_m, not_enough_data).
Json benchRegistration(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
