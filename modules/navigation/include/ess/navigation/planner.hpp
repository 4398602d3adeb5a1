#pragma once
// The global path (Sec. 2.5.1): A* (or Dijkstra) over the grid's 8-connected cells. Cells closer
// than robot_radius_m to an obstacle are forbidden (except leaving them, from a start that is
// inside that margin, toward more clearance); within cost_distance_m of an obstacle a step costs
// more, growing linearly to (1 + cost_weight) at the margin, so that the path keeps away from
// obstacles where there is room. Unknown cells count as free (the map is built while driving).
// The forbidden margin is robot_radius_m + extra_margin_m plus half a cell.

#include "ess/navigation/grid.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <utility>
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
/// capped at `cap_m` (a two-pass raster transform: exact for the 3x3 chamfer, O(cells)).
std::vector<float> clearance(const Grid& grid, double cap_m);

/// The global planner with its map-derived state kept between plans: the clearance field and the
/// per-cell step cost are computed once per map (setMap) and then only where cells changed
/// (mapChanged: the window a merged local grid touched; the update is lazy, at the next plan).
/// The search is A* with the octile distance (admissible: every step costs at least its length)
/// on compact arrays reused from plan to plan, with a binary heap (lazy deletion).
class Planner {
 public:
  explicit Planner(const PlannerConfig& cfg);
  const PlannerConfig& config() const { return cfg_; }
  /// The whole map is new (or was cleared): everything is recomputed at the next plan.
  void setMap(const Grid& grid);
  /// The cells in `w` changed.
  void mapChanged(const CellWindow& w);
  /// Brings the field up to date with `grid` now (plan() does it too).
  void refresh(const Grid& grid);
  PlanResult plan(const Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal);
  /// The clearance field (capped at margin + cost_distance + a cell) as of the last refresh.
  const std::vector<float>& field() const { return field_; }
  /// The forbidden margin: robot_radius_m + extra_margin_m + half a cell.
  double margin(const Grid& grid) const;
  /// Cells whose clearance was recomputed so far (full and incremental: the work done).
  std::size_t cellsRecomputed() const { return recomputed_; }

 private:
  void recompute(const Grid& grid, const CellWindow& w);
  PlannerConfig cfg_;
  int nx_ = 0, ny_ = 0;
  bool all_dirty_ = true;
  CellWindow dirty_;
  std::vector<float> field_, factor_;  // clearance (m); step cost factor (inf: forbidden)
  std::vector<float> g_;
  std::vector<int> parent_;
  std::vector<std::uint32_t> seen_;    // the plan that last touched a cell (no clearing per plan)
  std::uint32_t stamp_ = 0;
  struct HeapItem {
    float f, h;
    int c;
  };
  std::vector<HeapItem> heap_;
  std::size_t recomputed_ = 0;
};

/// A path from `start` to `goal` on `grid` (a Planner used once: the field computed for it).
PlanResult planPath(const Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal, const PlannerConfig& cfg);

/// The clearance of a point (inside the grid) given the clearance field.
double clearanceAt(const Grid& grid, const std::vector<float>& field, const Eigen::Vector2d& p);

}  // namespace ess::navigation
