#pragma once
// A dense grid of voxel states (free / occupied / unknown): the ray caster's map. OctoMap stays
// the map of record and the exchange format; this is its fast, flat copy.

#include "ess/world/voxel_grid.hpp"

#include <cstdint>
#include <vector>

namespace octomap {
class OcTree;
}

namespace ess::raycast {

enum class VoxelState : std::uint8_t { Free = 0, Occupied = 1, Unknown = 2 };

class StateGrid {
 public:
  /// Every voxel set to `fill`.
  StateGrid(const world::GridGeometry& geometry, VoxelState fill);
  /// From a voxel model: occupied where `grid` is non-zero, `other` elsewhere (Free for a prior
  /// model whose free space is implied, Unknown for a map being explored).
  static StateGrid fromVoxelGrid(const world::VoxelGrid& grid, VoxelState other = VoxelState::Free);
  /// From an OctoMap tree over `geometry`: each voxel takes the state of the tree at its centre
  /// (occupied, free, or unknown where the tree has no node).
  static StateGrid fromOctree(const octomap::OcTree& tree, const world::GridGeometry& geometry);

  StateGrid(const StateGrid&) = delete;
  StateGrid& operator=(const StateGrid&) = delete;
  StateGrid(StateGrid&&) = default;
  StateGrid& operator=(StateGrid&&) = default;

  const world::GridGeometry& geometry() const { return geom_; }
  VoxelState at(const Eigen::Vector3i& v) const { return static_cast<VoxelState>(data_[geom_.index(v)]); }
  void set(const Eigen::Vector3i& v, VoxelState s) { data_[geom_.index(v)] = static_cast<std::uint8_t>(s); }
  /// Raw states (values of VoxelState), x fastest.
  const std::vector<std::uint8_t>& data() const { return data_; }
  std::vector<std::uint8_t>& data() { return data_; }
  std::size_t count(VoxelState s) const;

 private:
  world::GridGeometry geom_;
  std::vector<std::uint8_t> data_;
};

}  // namespace ess::raycast
