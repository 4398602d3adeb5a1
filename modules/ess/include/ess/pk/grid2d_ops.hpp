#pragma once
// Operations on 2D occupancy grids for scanning-position planning (Sec. 3.3.1, 3.3.5).

#include "ess/world/projection.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace ess::pk {

using world::Grid2D;

/// Morphological dilation of the occupied cells by a disk of `radius_m` (cells whose centres lie
/// within the radius of an occupied cell's centre become occupied).
Grid2D inflate(const Grid2D& grid, double radius_m);

/// Cells reachable from `start` over free cells, 8-connected without cutting corners (a diagonal
/// step needs both orthogonal neighbours free). Empty when the start is outside or occupied.
std::vector<std::uint8_t> reachableFrom(const Grid2D& grid, const Eigen::Vector2i& start);

/// Cell holding a point, (-1, -1) style out-of-grid indices are possible: check with contains().
inline Eigen::Vector2i cellOf(const Grid2D& g, const Eigen::Vector2d& p) {
  return ((p - g.origin) / g.resolution).array().floor().cast<int>();
}
inline Eigen::Vector2d cellCenter(const Grid2D& g, const Eigen::Vector2i& c) {
  return g.origin + (c.cast<double>().array() + 0.5).matrix() * g.resolution;
}

/// Single-source shortest paths on the free cells (8-connected, costs 1 and sqrt(2) in cells,
/// no corner cutting). dist is in cells (infinity where unreachable); parent holds the previous
/// cell's linear index (-1 at the source and unreachable cells).
struct ShortestPaths {
  std::vector<double> dist;
  std::vector<std::int32_t> parent;
};
ShortestPaths dijkstra(const Grid2D& grid, const Eigen::Vector2i& source);
/// The cells from the source to `target` (inclusive), empty when unreachable.
std::vector<Eigen::Vector2i> extractPath(const Grid2D& grid, const ShortestPaths& sp, const Eigen::Vector2i& target);

}  // namespace ess::pk
