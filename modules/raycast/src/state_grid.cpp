#include "ess/raycast/state_grid.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>


namespace ess::raycast {

StateGrid::StateGrid(const world::GridGeometry& geometry, VoxelState fill)
    : geom_(geometry), data_(geometry.numVoxels(), static_cast<std::uint8_t>(fill)) {}

StateGrid StateGrid::fromVoxelGrid(const world::VoxelGrid& grid, VoxelState other) {
  StateGrid s(grid.geometry(), other);
  const auto& src = grid.data();
  auto& dst = s.data_;
  const auto occ = static_cast<std::uint8_t>(VoxelState::Occupied);
  for (std::size_t i = 0; i < src.size(); ++i)
    if (src[i]) dst[i] = occ;
  return s;
}

std::size_t StateGrid::count(VoxelState s) const {
  return static_cast<std::size_t>(std::count(data_.begin(), data_.end(), static_cast<std::uint8_t>(s)));
}

namespace {

// True when the grid's voxels coincide with the tree's finest keys (same resolution, origin a
// multiple of it), so that leaves can be copied as key ranges.
bool alignedWith(const octomap::OcTree& tree, const world::GridGeometry& g) {
  if (std::fabs(tree.getResolution() - g.resolution) > 1e-9 * g.resolution) return false;
  for (int a = 0; a < 3; ++a) {
    const double u = g.origin[a] / g.resolution;
    if (std::fabs(u - std::round(u)) > 1e-6) return false;
  }
  return true;
}

}  // namespace

StateGrid StateGrid::fromOctree(const octomap::OcTree& tree, const world::GridGeometry& g) {
  StateGrid s(g, VoxelState::Unknown);
  if (g.numVoxels() == 0) return s;
  const auto occ = static_cast<std::uint8_t>(VoxelState::Occupied);
  const auto fre = static_cast<std::uint8_t>(VoxelState::Free);
  auto& d = s.data_;

  if (!alignedWith(tree, g)) {
    // General case: search the tree at every voxel centre.
    std::size_t idx = 0;
    for (int k = 0; k < g.size.z(); ++k)
      for (int j = 0; j < g.size.y(); ++j)
        for (int i = 0; i < g.size.x(); ++i, ++idx) {
          const Eigen::Vector3d c = g.center({i, j, k});
          const octomap::OcTreeNode* n = tree.search(c.x(), c.y(), c.z());
          if (n) d[idx] = tree.isNodeOccupied(n) ? occ : fre;
        }
    return s;
  }

  // Aligned: every leaf (possibly pruned, covering 2^l voxels per axis) sets the voxels whose
  // centres it holds. Leaf key ranges come from the leaf's key and depth (exact integers).
  const int tree_depth = static_cast<int>(tree.getTreeDepth());
  const int max_val = 1 << (tree_depth - 1);  // OctoMap's tree_max_val: key of coordinate 0
  Eigen::Vector3i off;  // key of grid voxel 0 minus 32768
  for (int a = 0; a < 3; ++a) off[a] = static_cast<int>(std::llround(g.origin[a] / g.resolution));
  const std::size_t sx = 1, sy = static_cast<std::size_t>(g.size.x()),
                    sz = static_cast<std::size_t>(g.size.x()) * g.size.y();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const int depth = static_cast<int>(it.getDepth());
    const int width = 1 << (tree_depth - depth);
    const octomap::OcTreeKey key = it.getIndexKey();  // the leaf's lowest key
    Eigen::Vector3i lo, hi;  // grid index range [lo, hi)
    bool empty = false;
    for (int a = 0; a < 3; ++a) {
      const int k0 = static_cast<int>(key[a]) - max_val - off[a];
      lo[a] = std::max(k0, 0);
      hi[a] = std::min(k0 + width, g.size[a]);
      if (lo[a] >= hi[a]) empty = true;
    }
    if (empty) continue;
    const std::uint8_t v = tree.isNodeOccupied(*it) ? occ : fre;
    for (int k = lo.z(); k < hi.z(); ++k)
      for (int j = lo.y(); j < hi.y(); ++j) {
        std::uint8_t* row = d.data() + k * sz + j * sy + lo.x() * sx;
        std::fill(row, row + (hi.x() - lo.x()), v);
      }
  }
  return s;
}

}  // namespace ess::raycast
