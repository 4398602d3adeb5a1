#include "ess/world/projection.hpp"

#include <algorithm>
#include <cmath>

namespace ess::world {

std::size_t Grid2D::countOccupied() const {
  return static_cast<std::size_t>(std::count_if(cells.begin(), cells.end(), [](std::uint8_t v) { return v != 0; }));
}

Grid2D projectOccupancy(const VoxelGrid& grid, double z_min_m, double z_max_m) {
  const auto& g = grid.geometry();
  Grid2D out;
  out.origin = g.origin.head<2>();
  out.resolution = g.resolution;
  out.width = g.size.x();
  out.height = g.size.y();
  out.cells.assign(static_cast<std::size_t>(out.width) * out.height, 0);
  const double eps = 1e-9 * g.resolution;
  for (int k = 0; k < g.size.z(); ++k) {
    const double zc = g.origin.z() + (k + 0.5) * g.resolution;
    if (zc < z_min_m - eps || zc > z_max_m + eps) continue;
    const std::uint8_t* layer = grid.data().data() + static_cast<std::size_t>(k) * out.width * out.height;
    for (std::size_t c = 0; c < out.cells.size(); ++c)
      if (layer[c]) out.cells[c] = 1;
  }
  return out;
}

}  // namespace ess::world
