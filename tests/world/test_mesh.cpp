#include "ess/world/footprint.hpp"
#include "ess/world/hall.hpp"
#include "ess/world/mesh.hpp"
#include "ess/world/primitives.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace ess::world;

namespace {
// Signed volume by the divergence theorem: positive for a closed outward-facing mesh.
double signedVolume(const Mesh& m) {
  double v = 0;
  for (const auto& f : m.faces)
    v += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6.0;
  return v;
}
}  // namespace

TEST(Primitives, BoxAreaVolumeAndOrientation) {
  const Mesh b = prim::boxMinMax({0, 0, 0}, {2, 3, 4});
  EXPECT_EQ(b.numTriangles(), 12u);
  EXPECT_NEAR(b.area(), 2 * (6 + 8 + 12), 1e-12);
  EXPECT_NEAR(signedVolume(b), 24.0, 1e-12);
}

TEST(Primitives, CylinderAndFrustumAreClosedAndOutward) {
  const int n = 64;
  const Mesh c = prim::cylinderZ(0.5, 0.0, 2.0, 1.0, -1.0, n);
  const double polygon_area = 0.5 * n * 0.25 * std::sin(2 * M_PI / n);
  EXPECT_NEAR(signedVolume(c), polygon_area * 2.0, 1e-9);
  const Mesh cone = prim::frustumZ(1.0, 0.0, 0.0, 3.0, 0, 0, n);
  EXPECT_NEAR(signedVolume(cone), 0.5 * n * std::sin(2 * M_PI / n) * 3.0 / 3.0, 1e-9);
  const Mesh link = prim::cylinderBetween({0, 0, 0}, {1, 1, 1}, 0.1, 16);
  EXPECT_GT(signedVolume(link), 0.0);
}

TEST(Primitives, PrismOfNonConvexOutline) {
  // An L shape of area 3 (unit squares), extruded 2 m: volume 6, both windings accepted.
  std::vector<Eigen::Vector2d> l = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  EXPECT_NEAR(signedVolume(prim::prismZ(l, 0, 2)), 6.0, 1e-12);
  std::reverse(l.begin(), l.end());
  EXPECT_NEAR(signedVolume(prim::prismZ(l, 0, 2)), 6.0, 1e-12);
  EXPECT_NEAR(signedVolume(prim::prismY(l, -1, 1)), 6.0, 1e-12);
}

TEST(Mesh, CleanDropsDegenerateFacesAndCountsErrors) {
  Mesh m = prim::boxMinMax({0, 0, 0}, {1, 1, 1});
  m.faces.emplace_back(0, 0, 1);  // repeated index
  m.vertices.push_back({0.5, 0, 0});
  m.faces.emplace_back(0, 1, static_cast<int>(m.vertices.size()) - 1);  // collinear: zero area
  m.faces.emplace_back(0, 1, 99);                                       // out of range
  const auto r = cleanMesh(m);
  EXPECT_EQ(r.degenerate_faces_dropped, 2u);
  EXPECT_EQ(r.out_of_range_faces, 1u);
  EXPECT_EQ(m.numTriangles(), 12u);
}

TEST(Mesh, NormalizeTemplatePutsCentroidAtOriginAndBottomAtZero) {
  Mesh m = prim::boxMinMax({3, 4, 1}, {5, 8, 2});
  const auto t = normalizeTemplate(m);
  EXPECT_TRUE(t.isApprox(Eigen::Vector3d(-4, -6, -1)));
  const auto c = m.surfaceCentroid();
  EXPECT_NEAR(c.x(), 0, 1e-12);
  EXPECT_NEAR(c.y(), 0, 1e-12);
  EXPECT_NEAR(m.bounds().min.z(), 0, 1e-12);
}

TEST(Mesh, PoseFromXyzRpyIsRzRyRx) {
  const auto p = poseFromXyzRpy({1, 2, 0}, {0, 0, M_PI / 2});
  EXPECT_TRUE((p * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(1, 3, 0)));
  const auto q = poseFromXyzRpy({0, 0, 0}, {M_PI / 2, 0, M_PI / 2});
  // Rx first maps y to z, then Rz leaves z.
  EXPECT_TRUE((q * Eigen::Vector3d(0, 1, 0)).isApprox(Eigen::Vector3d(0, 0, 1)));
}

TEST(Footprint, HullTransformAndOverlap) {
  const Polygon2 sq = footprintOf(prim::boxMinMax({-1, -1, 0}, {1, 1, 1}));
  ASSERT_EQ(sq.size(), 4u);
  const Polygon2 moved = transformFootprint(sq, 1.5, 0, 0);
  const Polygon2 far = transformFootprint(sq, 2.5, 0, 0);
  const Polygon2 diag = transformFootprint(sq, 2.6, 0, M_PI / 4);  // corner reaches x = 1.19
  EXPECT_TRUE(convexOverlap(sq, moved));
  EXPECT_FALSE(convexOverlap(sq, far));
  EXPECT_FALSE(convexOverlap(sq, transformFootprint(sq, 2.0, 0, 0)));  // touching is no overlap
  EXPECT_FALSE(convexOverlap(sq, diag));
  EXPECT_TRUE(convexOverlap(sq, transformFootprint(sq, 2.3, 0, M_PI / 4)));
}

TEST(Hall, ShellHasFloorRoofWallsAndPillars) {
  HallConfig h;
  h.x_min_m = 0; h.x_max_m = 10; h.y_min_m = 0; h.y_max_m = 5; h.height_m = 4;
  h.start_xy = {1, 1};
  h.pillars = {{5, 2.5}};
  h.checkValid();
  const Mesh m = buildHallShell(h);
  EXPECT_EQ(m.numTriangles(), 12u + 12u);
  const auto b = m.bounds();
  EXPECT_TRUE(b.min.isApprox(Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(b.max.isApprox(Eigen::Vector3d(10, 5, 4)));
  h.pillars = {{20, 2}};
  EXPECT_THROW(h.checkValid(), std::invalid_argument);
}
