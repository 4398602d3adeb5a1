#include "ess/world/primitives.hpp"
#include "ess/world/sampling.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace ess::world;

namespace {
std::size_t countIn(const LabeledCloud& c, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  std::size_t n = 0;
  for (const auto& p : c.points)
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) ++n;
  return n;
}
}  // namespace

TEST(Sampling, BoxDensityWithinFivePercentPerFace) {
  const Mesh box = prim::boxMinMax({0, 0, 0}, {1.0, 0.5, 0.8});
  std::mt19937_64 rng(42);
  LabeledCloud c;
  const double density = 10000;  // 1 point per cm^2
  sampleSurface(box, density, 7, rng, c);
  EXPECT_NEAR(static_cast<double>(c.size()), box.area() * density, 0.05 * box.area() * density);
  for (auto l : c.labels) ASSERT_EQ(l, 7);
  // Top face (0.5 m^2): points at z = 0.8.
  const float eps = 1e-5f;
  const auto top = countIn(c, {-1, -1, 0.8f - eps}, {2, 2, 0.8f + eps});
  EXPECT_NEAR(top, 5000.0, 250.0);
  // A 0.2 x 0.2 m patch of the top face: 400 expected, uniform across the face.
  const auto patch = countIn(c, {0.1f, 0.1f, 0.8f - eps}, {0.3f, 0.3f, 0.8f + eps});
  EXPECT_NEAR(patch, 400.0, 0.2 * 400.0);  // Poisson-like: 5 sigma of sqrt(400)
  // Every point lies on the surface.
  for (const auto& p : c.points) {
    const bool on = std::fabs(p.x()) < eps || std::fabs(p.x() - 1.0f) < eps || std::fabs(p.y()) < eps ||
                    std::fabs(p.y() - 0.5f) < eps || std::fabs(p.z()) < eps || std::fabs(p.z() - 0.8f) < eps;
    ASSERT_TRUE(on);
  }
}

TEST(Sampling, CylinderDensityWithinFivePercent) {
  const Mesh cyl = prim::cylinderZ(0.3, 0.0, 1.5, 0, 0, 48);
  std::mt19937_64 rng(3);
  LabeledCloud c;
  sampleSurface(cyl, 2500, 0, rng, c);
  EXPECT_NEAR(static_cast<double>(c.size()), cyl.area() * 2500, 0.05 * cyl.area() * 2500);
}

TEST(Sampling, SameSeedSamePoints) {
  const Mesh box = prim::boxMinMax({0, 0, 0}, {1, 1, 1});
  LabeledCloud a, b, d;
  std::mt19937_64 r1(5), r2(5), r3(6);
  sampleSurface(box, 500, 0, r1, a);
  sampleSurface(box, 500, 0, r2, b);
  sampleSurface(box, 500, 0, r3, d);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.points[i], b.points[i]);
  EXPECT_FALSE(a.size() == d.size() && a.points == d.points);
}
