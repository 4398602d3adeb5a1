#include "ess/world/primitives.hpp"
#include "ess/world/projection.hpp"
#include "ess/world/voxel_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>

using namespace ess::world;

namespace {
using Key = std::tuple<int, int, int>;
std::set<Key> occupiedSet(const VoxelGrid& g, const Eigen::Vector3i& offset = Eigen::Vector3i::Zero()) {
  std::set<Key> s;
  for (const auto& v : g.occupiedVoxels()) {
    const Eigen::Vector3i w = v + offset;
    s.emplace(w.x(), w.y(), w.z());
  }
  return s;
}
// The 0.1 m grid over [-0.5, 0.95]^3 of the boundary tests.
VoxelGrid aroundTheOrigin() {
  Aabb b;
  b.extend(Eigen::Vector3d(-0.5, -0.5, -0.5));
  b.extend(Eigen::Vector3d(0.95, 0.95, 0.95));
  return VoxelGrid(GridGeometry::covering(b, 0.1));
}
Eigen::Vector3i gridIndexOffset(const GridGeometry& g) {
  return (g.origin / g.resolution).array().round().cast<int>();
}
}  // namespace

TEST(GridGeometry, CoveringIsAlignedAndHalfOpen) {
  Aabb b;
  b.extend(Eigen::Vector3d(-25, -17, 0));
  b.extend(Eigen::Vector3d(25, 17, 10));
  const auto g = GridGeometry::covering(b, 0.1);
  EXPECT_EQ(g.size, Eigen::Vector3i(501, 341, 101));  // the far walls sit in the last voxel
  EXPECT_NEAR(g.origin.x(), -25.0, 1e-9);
  EXPECT_EQ(g.voxelOf({0.05, 0.05, 0.05}), Eigen::Vector3i(250, 170, 0));
}

TEST(Voxelize, AxisAlignedBoxGivesExactShell) {
  // Box corners off the voxel boundaries: [0.25, 1.25] x [0.25, 0.85] x [0.05, 0.55] at 0.1 m.
  const Mesh box = prim::boxMinMax({0.25, 0.25, 0.05}, {1.25, 0.85, 0.55});
  Aabb b;
  b.extend(Eigen::Vector3d(0, 0, 0));
  b.extend(Eigen::Vector3d(1.5, 1.0, 1.0));
  VoxelGrid grid(GridGeometry::covering(b, 0.1));
  voxelizeSurface(box, grid);
  std::set<Key> expected;
  for (int i = 2; i <= 12; ++i)
    for (int j = 2; j <= 8; ++j)
      for (int k = 0; k <= 5; ++k)
        if (i == 2 || i == 12 || j == 2 || j == 8 || k == 0 || k == 5) expected.emplace(i, j, k);
  EXPECT_EQ(occupiedSet(grid), expected);
}

TEST(Voxelize, FacesOnVoxelBoundariesBelongToTheVoxelAbove) {
  // A floor quad exactly at z = 0 and a box [0, 0.3]^3 whose faces lie on boundaries.
  VoxelGrid grid = aroundTheOrigin();
  const auto off = gridIndexOffset(grid.geometry());
  voxelizeSurface(prim::boxMinMax({0, 0, 0}, {0.3, 0.3, 0.3}), grid);
  std::set<Key> expected;  // indices relative to the world origin
  for (int i = 0; i <= 3; ++i)
    for (int j = 0; j <= 3; ++j)
      for (int k = 0; k <= 3; ++k)
        if (i == 0 || i == 3 || j == 0 || j == 3 || k == 0 || k == 3) expected.emplace(i, j, k);
  EXPECT_EQ(occupiedSet(grid, off), expected);
}

TEST(Voxelize, BoundaryTouchesAreTheVoxelsBelowFacesOnBoundaries) {
  // The box [0, 0.3]^3 of the previous test: its faces at 0 and 0.3 lie on voxel boundaries, so
  // the closed voxels in [-1, 3]^3 touch its surface; all but the occupied shell and the inner
  // voxel (1, 1, 1), which touches nothing, are boundary touches.
  VoxelGrid grid = aroundTheOrigin();
  const auto off = gridIndexOffset(grid.geometry());
  const Mesh box = prim::boxMinMax({0, 0, 0}, {0.3, 0.3, 0.3});
  voxelizeSurface(box, grid, 1);
  const std::set<Key> shell = occupiedSet(grid, off);
  EXPECT_EQ(markBoundaryTouches(box, grid, 2), 68u);
  std::set<Key> expected, marked;
  for (int i = -1; i <= 3; ++i)
    for (int j = -1; j <= 3; ++j)
      for (int k = -1; k <= 3; ++k)
        if (!shell.count({i, j, k}) && Key(i, j, k) != Key(1, 1, 1)) expected.emplace(i, j, k);
  for (const auto& v : grid.occupiedVoxels())
    if (grid.at(v) == 2) marked.emplace(v.x() + off.x(), v.y() + off.y(), v.z() + off.z());
  EXPECT_EQ(marked, expected);
  EXPECT_EQ(occupiedSet(grid, off).size(), shell.size() + 68u);  // the shell kept its value

  // Faces off the boundaries touch no voxel only on its boundary.
  VoxelGrid off_grid = aroundTheOrigin();
  const Mesh inner = prim::boxMinMax({0.05, 0.05, 0.05}, {0.25, 0.25, 0.35});
  voxelizeSurface(inner, off_grid, 1);
  EXPECT_EQ(markBoundaryTouches(inner, off_grid, 2), 0u);
}

TEST(Voxelize, TiltedPlaneMatchesAnalyticColumns) {
  // Plane z = 0.37 + 0.43 x (voxel units, res 1) over x in [0.2, 7.3], y in [0.4, 2.6].
  const double c0 = 0.37, slope = 0.43;
  auto z = [&](double x) { return c0 + slope * x; };
  Mesh quad;
  quad.vertices = {{0.2, 0.4, z(0.2)}, {7.3, 0.4, z(7.3)}, {7.3, 2.6, z(7.3)}, {0.2, 2.6, z(0.2)}};
  quad.faces = {{0, 1, 2}, {0, 2, 3}};
  Aabb b;
  b.extend(Eigen::Vector3d(0, 0, 0));
  b.extend(Eigen::Vector3d(8.5, 3.5, 5.5));
  VoxelGrid grid(GridGeometry::covering(b, 1.0));
  voxelizeSurface(quad, grid);
  std::set<Key> expected;
  for (int i = 0; i <= 7; ++i) {
    const double x0 = std::max(0.2, double(i)), x1 = std::min(7.3, i + 1.0);
    if (x0 > x1) continue;
    for (int k = static_cast<int>(std::floor(z(x0))); k <= static_cast<int>(std::floor(z(x1))); ++k)
      for (int j = 0; j <= 2; ++j) expected.emplace(i, j, k);
  }
  EXPECT_EQ(occupiedSet(grid), expected);
}

TEST(Voxelize, SmallTriangleInsideOneVoxel) {
  EXPECT_TRUE(triangleOverlapsVoxel({0.01, 0.01, 0.01}, {0.05, 0.01, 0.01}, {0.01, 0.05, 0.02}, {0, 0, 0}, 0.1));
  EXPECT_FALSE(triangleOverlapsVoxel({0.11, 0.01, 0.01}, {0.15, 0.01, 0.01}, {0.11, 0.05, 0.02}, {0, 0, 0}, 0.1));
  // Crossing the voxel without a vertex inside it.
  EXPECT_TRUE(triangleOverlapsVoxel({-1, 0.05, 0.05}, {1, 0.05, 0.05}, {0, 2, 0.05}, {0, 0, 0}, 0.1));
  // Its plane passes near the box but misses it.
  EXPECT_FALSE(triangleOverlapsVoxel({-1, -1, 0.2}, {1, -1, 0.2}, {0, 1, 0.25}, {0, 0, 0}, 0.1));
}

TEST(Projection, BandSelectsLayersByVoxelCentre) {
  Aabb b;
  b.extend(Eigen::Vector3d(0, 0, 0));
  b.extend(Eigen::Vector3d(0.95, 0.95, 1.95));
  VoxelGrid grid(GridGeometry::covering(b, 0.1));
  grid.set({1, 1, 0}, 1);  // centre 0.05: below the band (floor)
  grid.set({2, 2, 1}, 1);  // centre 0.15: in
  grid.set({3, 3, 8}, 1);  // centre 0.85: in
  grid.set({4, 4, 9}, 1);  // centre 0.95: above
  const Grid2D p = projectOccupancy(grid, 0.1, 0.9);
  EXPECT_EQ(p.countOccupied(), 2u);
  EXPECT_EQ(p.at(2, 2), 1);
  EXPECT_EQ(p.at(3, 3), 1);
  EXPECT_EQ(p.at(1, 1), 0);
  EXPECT_EQ(p.at(4, 4), 0);
}

TEST(Voxelize, FarWallsOnBoundariesAreFilledCompletely) {
  // The hall shell's far walls and roof lie exactly on voxel boundaries at large coordinates.
  Mesh shell;
  auto quad = [&shell](Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, Eigen::Vector3d d) {
    const int i = static_cast<int>(shell.vertices.size());
    shell.vertices.insert(shell.vertices.end(), {a, b, c, d});
    shell.faces.emplace_back(i, i + 1, i + 2);
    shell.faces.emplace_back(i, i + 2, i + 3);
  };
  quad({25, -17, 0}, {25, 17, 0}, {25, 17, 10}, {25, -17, 10});      // east wall x = 25
  quad({-25, 17, 0}, {25, 17, 0}, {25, 17, 10}, {-25, 17, 10});      // north wall y = 17
  quad({-25, -17, 10}, {25, -17, 10}, {25, 17, 10}, {-25, 17, 10});  // roof z = 10
  Aabb b;
  b.extend(Eigen::Vector3d(-25, -17, 0));
  b.extend(Eigen::Vector3d(25, 17, 10));
  VoxelGrid grid(GridGeometry::covering(b, 0.1));
  voxelizeSurface(shell, grid);
  const auto s = grid.geometry().size;  // 501 x 341 x 101
  std::size_t east = 0, north = 0, roof = 0;
  for (int k = 0; k < s.z(); ++k)
    for (int j = 0; j < s.y(); ++j) east += grid.at({500, j, k});
  for (int k = 0; k < s.z(); ++k)
    for (int i = 0; i < s.x(); ++i) north += grid.at({i, 340, k});
  for (int j = 0; j < s.y(); ++j)
    for (int i = 0; i < s.x(); ++i) roof += grid.at({i, j, 100});
  EXPECT_EQ(east, 341u * 101u);
  EXPECT_EQ(north, 501u * 101u);
  EXPECT_EQ(roof, 501u * 341u);
  // Nothing spills into the neighbouring layers.
  EXPECT_EQ(grid.countOccupied(), 341u * 101 + 501u * 101 + 501u * 341 - 101 - 341 - 501 + 1);
}
