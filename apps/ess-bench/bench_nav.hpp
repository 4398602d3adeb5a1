#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// Navigation on the default factory (issue #14): the grid at 0.1 m from the objects' footprints
/// and the hall, a factory-wide path from the start to the far corner by our A* with the obstacle
/// cost, beside plain Dijkstra without the cost (the shortest grid path) in the same run; then
/// MRPT's reactive step following that path with a kinematic robot (obstacles from the grid within
/// the PTG range). Keys nav.*: plan_ms (target 100), baseline_dijkstra_ms, path_length_m,
/// shortest_length_m, length_ratio, min_clearance_m of both, reactive_step_ms mean and p95
/// (target 5), obstacle_points per step.
Json benchNav(const std::string& source_dir);
}  // namespace ess::bench
