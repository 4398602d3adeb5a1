#pragma once
// Voxel model files: the project's run-length encoded grid, OctoMap .bt, and 2D grid maps.

#include "ess/world/projection.hpp"
#include "ess/world/voxel_grid.hpp"

#include <string>

namespace ess::io {

/// Writes the dense grid as "ESSGRID 1" text header + run-length encoded bytes.
void writeGrid(const std::string& path, const world::VoxelGrid& grid);
world::VoxelGrid readGrid(const std::string& path);

/// Writes the occupied voxels into an OctoMap OcTree at the grid's resolution (voxel centres map
/// to the same OctoMap keys since the grid is aligned to multiples of the resolution), pruned,
/// as a binary .bt. Returns the number of occupied leaves written.
std::size_t writeOctomapBt(const std::string& path, const world::VoxelGrid& grid);
/// Reads a .bt and marks, in a grid of `geometry`, every voxel whose centre is occupied in the tree.
world::VoxelGrid readOctomapBtIntoGrid(const std::string& path, const world::GridGeometry& geometry);

/// 2D grid as a map_server-style PGM (occupied 0, free 254, row 0 = largest y) plus YAML
/// (image, resolution, origin). Returns nothing; throws ess::IoError.
void writeGridMap(const std::string& pgm_path, const std::string& yaml_path, const world::Grid2D& grid);

}  // namespace ess::io
