#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// The Naex-like baseline beside ESS on the same world (issue #15 item 3; thesis Tab. 4.1/4.2 vs
/// Tab. 4.7): the default factory disturbed with 'nine' (seed 1). Naex: the simulated robot
/// (HuskySim, RendererNode, SlamNode, NavNode, NaexNode in-process, the simulation clock as fast as
/// possible) explores with the LiDAR alone under params/experiments/naex_nine.ini (params/deploy/
/// nodes.ini with its budget), its 2 cm map is checked (ess-check --cloud, with
/// params/experiments/naex_check.ini: 2 cm voxels, 3 cm inliers). ESS: the default offline
/// mission (params/ess.ini: 15 PK SPs, 25 scans), ess-register, the check - as check_real and
/// registration run them. Keys naex.*: path_m, sim_s, wall_s (exploration + check),
/// explore_wall_s, map_points, goals, backups, end_reason, returned, collisions, localization_ate_xy_m,
/// accuracy@T and sensitivity@T (T = 0.005, 0.01, 0.02, 0.05 m), median_xy_error_m,
/// p90_xy_error_m, not_enough_data; the same check keys as ess_nine.* with ess_nine.scans,
/// mission_s, registration_s, check_s, wall_s.
Json benchNaex(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
