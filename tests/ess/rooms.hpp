#pragma once
// Hand-made worlds for planner tests: a closed room (the hall shell) with boxes, voxelized.

#include "ess/raycast/state_grid.hpp"
#include "ess/world/hall.hpp"
#include "ess/world/primitives.hpp"
#include "ess/world/voxel_grid.hpp"

#include <utility>
#include <vector>

namespace ess::test {

/// The room [0, X] x [0, Y] x [0, Z] (floor, walls, roof as surfaces) plus axis-aligned boxes
/// (min, max corners), as a state grid: surface voxels occupied, everything else free.
inline raycast::StateGrid room(double X, double Y, double Z,
                               const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& boxes,
                               double res = 0.1) {
  world::HallConfig h;
  h.x_min_m = 0;
  h.x_max_m = X;
  h.y_min_m = 0;
  h.y_max_m = Y;
  h.height_m = Z;
  world::Mesh m = world::buildHallShell(h);
  for (const auto& [lo, hi] : boxes) m.append(world::prim::boxMinMax(lo, hi));
  world::VoxelGrid g(world::GridGeometry::covering(m.bounds(), res));
  world::voxelizeSurface(m, g);
  return raycast::StateGrid::fromVoxelGrid(g, raycast::VoxelState::Free);
}

}  // namespace ess::test
