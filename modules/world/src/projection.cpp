#include "ess/world/projection.hpp"

#include <algorithm>
#include <cmath>

namespace ess::world {

std::size_t Grid2D::countOccupied() const {
  return static_cast<std::size_t>(std::count_if(cells.begin(), cells.end(), [](std::uint8_t v) { return v != 0; }));
}

Grid2D projectLayers(const GridGeometry& g, const std::vector<std::uint8_t>& data, std::uint8_t occupied,
                     double z_min_m, double z_max_m) {
  Grid2D out;
  out.origin = g.origin.head<2>();
  out.resolution = g.resolution;
  out.width = g.size.x();
  out.height = g.size.y();
  out.cells.assign(static_cast<std::size_t>(out.width) * out.height, 0);
  const double eps = 1e-9 * g.resolution;
  const std::size_t layer = out.cells.size();
  for (int k = 0; k < g.size.z(); ++k) {
    const double zc = g.origin.z() + (k + 0.5) * g.resolution;
    if (zc < z_min_m - eps || zc > z_max_m + eps) continue;
    const std::uint8_t* d = data.data() + static_cast<std::size_t>(k) * layer;
    for (std::size_t c = 0; c < layer; ++c)
      if (d[c] == occupied) out.cells[c] = 1;
  }
  return out;
}

Grid2D projectOccupancy(const VoxelGrid& grid, double z_min_m, double z_max_m) {
  // The occupancy model stores 1 for occupied voxels.
  return projectLayers(grid.geometry(), grid.data(), 1, z_min_m, z_max_m);
}

}  // namespace ess::world
