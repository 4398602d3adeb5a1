#pragma once
// The drives of the `slam` benchmark, reusable (e.g. exported as a rawlog for MRPT's icp-slam):
// the demo's factory drive (the PK plan's ordered SPs and its Dijkstra paths, run in-process with
// params/ess.ini) and the corridor drive. The drive itself (truth, odometry, detections) and its
// scans come from ess::slamdrive.
#include "ess/localization/localizer.hpp"
#include "ess/slamdrive/drive.hpp"

#include <Eigen/Core>
#include <string>
#include <vector>

namespace ess::bench {

/// The PK plan's path on the default factory (start, then the SPs in 2-opt order along the
/// planner's grid paths), as waypoints about 1 m apart, cut after `max_length_m` (<= 0: whole).
std::vector<Eigen::Vector2d> factoryDrivePath(const std::string& source_dir, double max_length_m);
/// The corridor drive: along the aisle's middle (y = 0.3), from x = -26 to x = 26.
std::vector<Eigen::Vector2d> corridorDrivePath();
/// The marker map of params/markers/<world>.ini.
std::vector<localization::MapMarker> markerMap(const std::string& source_dir, const std::string& world);

}  // namespace ess::bench
