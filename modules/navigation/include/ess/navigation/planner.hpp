#pragma once
// The global path (Sec. 2.5.1): A* (or Dijkstra) over the grid's 8-connected cells. Cells closer
// than robot_radius_m to an obstacle are forbidden (except leaving them, from a start that is
// inside that margin, toward more clearance); within cost_distance_m of an obstacle a step costs
// more, growing linearly to (1 + cost_weight) at the margin, so that the path keeps away from
// obstacles where there is room. Unknown cells count as free (the map is built while driving).
// The forbidden margin is robot_radius_m + extra_margin_m plus half a cell.

#include "ess/navigation/grid.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace ess::navigation {

struct PlannerConfig {
  double robot_radius_m = 0.45;    ///< forbidden closer than this to an obstacle (the base's disc)
  double extra_margin_m = 0.15;    ///< and this much more (room for the reactive navigation to manoeuvre)
  double cost_distance_m = 1.0;    ///< the extra cost fades out at this clearance beyond the radius
  double cost_weight = 4.0;        ///< extra cost factor at the margin (0: plain shortest path)
  bool use_heuristic = true;       ///< A* (octile distance); false: Dijkstra
  void checkValid() const;
};

enum class PlanStatus { Ok, StartOutside, GoalOutside, StartBlocked, GoalBlocked, Unreachable };
const char* toString(PlanStatus s);

struct PlanResult {
  PlanStatus status = PlanStatus::Unreachable;
  std::vector<Eigen::Vector2d> path;  ///< cell centres from start to goal (start and goal exact)
  double length_m = 0.0;              ///< Euclidean length of `path`
  std::size_t expanded = 0;           ///< cells taken from the queue
  std::string reason;                 ///< empty when Ok
  bool ok() const { return status == PlanStatus::Ok; }
};

/// Clearance of every cell: the distance (m, 8-connected chamfer) to the nearest obstacle cell,
/// capped at `cap_m`.
std::vector<float> clearance(const Grid& grid, double cap_m);

/// A path from `start` to `goal` on `grid`.
PlanResult planPath(const Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal, const PlannerConfig& cfg);

/// The clearance of a point (inside the grid) given the clearance field.
double clearanceAt(const Grid& grid, const std::vector<float>& field, const Eigen::Vector2d& p);

}  // namespace ess::navigation
