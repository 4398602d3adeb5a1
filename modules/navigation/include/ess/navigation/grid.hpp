#pragma once
// The traversability grid (Sec. 2.5): LiDAR points in the world frame are binned into x-y cells;
// a cell whose highest point rises more than max_step_m above the floor or above its lowest
// observed neighbour is an obstacle, else free. Points below the floor (reflections on a shiny
// floor, Sec. 2.5) are dropped first, points above the robot do not block. Each scan's local grid
// (within max_range_m of the sensor) is merged into the global grid: the cells it observed take
// its verdict, the others keep theirs.

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace ess::navigation {

enum class Cell : std::uint8_t { Unknown = 0, Free = 1, Obstacle = 2 };

struct TraversabilityConfig {
  double resolution_m = 0.1;        ///< cell edge
  double floor_z_m = 0.0;           ///< floor level in the world frame
  double floor_tolerance_m = 0.05;  ///< points lower than floor_z_m - this are reflections: dropped
  double max_step_m = 0.08;         ///< a height difference above this makes the higher cell an obstacle
  double max_obstacle_z_m = 2.5;    ///< points higher than this above the floor do not block (the robot and its scanner mast pass under)
  double max_range_m = 8.0;         ///< the local grid's radius around the sensor
  /// A cell nearer than this to the sensor that shows only floor does not clear a known obstacle:
  /// from there the LiDAR's vertical field of view (the OS0's 45 deg up, at 1 m) does not reach
  /// max_obstacle_z_m above the cell, so an overhang seen from afar (a manipulator's arm over the
  /// aisle) is not forgotten as the robot comes close. Unknown cells still become free. 0: any.
  double clear_min_range_m = 1.5;
  /// Throws std::invalid_argument naming the bad field.
  void checkValid() const;
};

/// A rectangle of cells [i0, i1] x [j0, j1] (empty when i1 < i0).
struct CellWindow {
  int i0 = 0, j0 = 0, i1 = -1, j1 = -1;
  bool empty() const { return i1 < i0 || j1 < j0; }
  void add(int i, int j);
  void add(const CellWindow& w);
};

/// A 2D grid over a rectangle of the world: the global traversability map.
class Grid {
 public:
  Grid(double x_min_m, double x_max_m, double y_min_m, double y_max_m, double resolution_m);
  Grid(const Grid&) = delete;  // a map is heavy: moved, never copied by accident
  Grid& operator=(const Grid&) = delete;
  Grid(Grid&&) = default;
  Grid& operator=(Grid&&) = default;

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double resolution() const { return res_; }
  double xMin() const { return x0_; }
  double yMin() const { return y0_; }
  double xMax() const { return x0_ + nx_ * res_; }
  double yMax() const { return y0_ + ny_ * res_; }
  bool inside(const Eigen::Vector2d& p) const;
  /// The cell of a point (call inside() first).
  int ix(double x) const { return static_cast<int>((x - x0_) / res_); }
  int iy(double y) const { return static_cast<int>((y - y0_) / res_); }
  Eigen::Vector2d centre(int ix, int iy) const { return {x0_ + (ix + 0.5) * res_, y0_ + (iy + 0.5) * res_}; }
  Cell at(int ix, int iy) const { return cells_[static_cast<std::size_t>(iy) * nx_ + ix]; }
  void set(int ix, int iy, Cell c) { cells_[static_cast<std::size_t>(iy) * nx_ + ix] = c; }
  /// The cell of a point, Unknown outside.
  Cell atPoint(const Eigen::Vector2d& p) const;
  /// Every cell back to Unknown (the operator's "clear the local map").
  void clear();
  std::size_t count(Cell c) const;
  /// Marks the cells covered by an axis-aligned rectangle (a prior map, tests).
  void fillRect(double x0, double y0, double x1, double y1, Cell c);

 private:
  double x0_, y0_, res_;
  int nx_, ny_;
  std::vector<Cell> cells_;
};

/// What one scan says: per observed cell, its verdict.
struct LocalGrid {
  struct Observed {
    int ix, iy;
    Cell cell;
    bool clears = true;  ///< a Free verdict that may replace an Obstacle (seen from clear_min_range_m or farther)
  };
  std::vector<Observed> cells;
  std::size_t points_used = 0, reflections_dropped = 0, above_dropped = 0;
};

/// The local traversability of one scan (`points_world`: the LiDAR points placed with the
/// localization pose; `sensor_xy`: where the sensor is), on `grid`'s cells.
LocalGrid localTraversability(const Grid& grid, const std::vector<Eigen::Vector3f>& points_world,
                              const Eigen::Vector2d& sensor_xy, const TraversabilityConfig& cfg);
/// Writes the local grid's verdicts into `grid`; returns the window of the cells that changed
/// (empty when none did: what the planner must update).
CellWindow merge(Grid& grid, const LocalGrid& local);

}  // namespace ess::navigation
