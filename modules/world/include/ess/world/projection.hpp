#pragma once
// The 2D projection of the 3D model used to place scanning positions (Sec. 3.3.1).

#include "ess/world/voxel_grid.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace ess::world {

/// A 2D grid; cell (i, j) covers [origin + (i, j) * res, origin + (i + 1, j + 1) * res).
struct Grid2D {
  Eigen::Vector2d origin{Eigen::Vector2d::Zero()};  ///< m
  double resolution = 0.1;                          ///< m
  int width = 0;                                    ///< cells along x
  int height = 0;                                   ///< cells along y
  std::vector<std::uint8_t> cells;                  ///< row-major (j * width + i); 1 = occupied

  bool contains(int i, int j) const { return i >= 0 && j >= 0 && i < width && j < height; }
  std::uint8_t at(int i, int j) const { return cells[static_cast<std::size_t>(j) * width + i]; }
  std::uint8_t& at(int i, int j) { return cells[static_cast<std::size_t>(j) * width + i]; }
  std::size_t countOccupied() const;
};

/// A cell is occupied when any voxel of its column whose centre z lies in [z_min_m, z_max_m] is
/// occupied (defaults of the thesis: 0.1 to 0.9 m).
Grid2D projectOccupancy(const VoxelGrid& grid, double z_min_m = 0.1, double z_max_m = 0.9);
/// The same over any dense byte grid of `geometry`: a voxel counts when its byte equals `occupied`.
Grid2D projectLayers(const GridGeometry& geometry, const std::vector<std::uint8_t>& data, std::uint8_t occupied,
                     double z_min_m, double z_max_m);

}  // namespace ess::world
