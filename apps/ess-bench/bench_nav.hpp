#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// Navigation on the default factory (issue #14): the grid at 0.1 m from the objects' footprints
/// and the hall, a factory-wide path from the start to the far corner. Planning: our Planner (its
/// clearance field kept between plans: clearance_full_ms once per map, clearance_update_ms for a
/// scan's 8 m window; plan_ms the A* search, target 100) beside plain Dijkstra without the cost
/// (the shortest grid path: baseline_dijkstra_ms, shortest_length_m) and the previous
/// implementation (field and A* per plan: baseline_previous_plan_ms) in the same run; path_length_m,
/// length_ratio, min_clearance_m of both. Then MRPT's reactive step following that path with a
/// kinematic robot for 600 steps: ours (boundary obstacle cells, no clearance diagram:
/// reactive_step_ms mean and p95, target 5) beside the previous setting (every obstacle cell,
/// MRPT's exact clearance: baseline_reactive_step_ms), their obstacle points, distance driven and
/// the smallest clearance on the way.
Json benchNav(const std::string& source_dir);
}  // namespace ess::bench
