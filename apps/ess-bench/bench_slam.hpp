#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// The localizer (ICP-SLAM + markers, params/robot.ini [localization]) on the demo's factory drive
/// (the PK plan's path, cut at 200 m) with the OS0-128 at 10 Hz and the Husky's 1 m/s, and on the
/// corridor (52 m) without and with markers; the wheel odometry alone as the baseline. Keys
/// slam.*: ms_per_scan (the localizer only, one core), ate_xy_m, ate_yaw_deg, corridor_ate_xy_m_icp_only,
/// corridor_ate_xy_m_markers, odometry_ate_xy_m, ... with the targets beside them.
Json benchSlam(const std::string& source_dir);
}  // namespace ess::bench
