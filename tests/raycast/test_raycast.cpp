// Ray casting: the dense DDA and OctoMap's castRay on the same hand-made room (typed tests with
// hand-computed expected voxels), their agreement on random worlds, scanner direction sets, and
// the StateGrid <-> OcTree conversions.
#include "ess/raycast/ray_caster.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/raycast/state_grid.hpp"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <stdexcept>
#include <type_traits>

using namespace ess::raycast;
using ess::world::GridGeometry;
using Eigen::Vector3d;
using Eigen::Vector3i;

namespace {

// The room: 6 x 4 x 3 m at 0.1 m, grid origin (-1, -2, 0), 60 x 40 x 30 voxels.
//   occupied: walls i = 0 and 59, j = 0 and 39, floor k = 0, roof k = 29; a pillar i 30-31, j 20-21;
//   free: a hole in the wall i = 59 at j 5-7, k 1-3;
//   unknown: a block i 45-54, j 30-37, k 1-28.
constexpr double kRes = 0.1;
const Vector3d kOrigin(-1.0, -2.0, 0.0);

GridGeometry roomGeometry() {
  GridGeometry g;
  g.origin = kOrigin;
  g.resolution = kRes;
  g.size = Vector3i(60, 40, 30);
  return g;
}

std::unique_ptr<StateGrid> makeRoom() {
  auto s = std::make_unique<StateGrid>(roomGeometry(), VoxelState::Free);
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 40; ++j)
      for (int i = 0; i < 60; ++i) {
        const bool wall = i == 0 || i == 59 || j == 0 || j == 39 || k == 0 || k == 29;
        const bool pillar = (i == 30 || i == 31) && (j == 20 || j == 21);
        const bool hole = i == 59 && j >= 5 && j <= 7 && k >= 1 && k <= 3;
        const bool unknown = i >= 45 && i < 55 && j >= 30 && j < 38 && k >= 1 && k < 29;
        if ((wall || pillar) && !hole) s->set({i, j, k}, VoxelState::Occupied);
        if (unknown) s->set({i, j, k}, VoxelState::Unknown);
      }
  return s;
}

// A point given in voxel units of the room grid (10.5 = the centre of voxel 10).
Vector3d P(double u, double v, double w) { return kOrigin + Vector3d(u, v, w) * kRes; }

CastQuery Q(double max_range = 60.0, bool stop_at_unknown = false) {
  CastQuery q;
  q.max_range_m = max_range;
  q.stop_at_unknown = stop_at_unknown;
  return q;
}

struct DenseKind {
  static constexpr bool kOctomap = false;
};
struct OctomapKind {
  static constexpr bool kOctomap = true;
};
struct SkipKind {
  static constexpr bool kOctomap = false;
  static constexpr bool kSkip = true;
};
template <class K, class = void>
struct IsSkip : std::false_type {};
template <class K>
struct IsSkip<K, std::void_t<decltype(K::kSkip)>> : std::true_type {};

template <class Kind>
class CasterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    room_ = makeRoom();
    if (Kind::kOctomap) {
      tree_ = toOctree(*room_);
      caster_ = std::make_unique<OctomapRayCaster>(*tree_, room_->geometry());
    } else if (IsSkip<Kind>::value) {
      caster_ = std::make_unique<SkipRayCaster>(*room_);
    } else {
      caster_ = std::make_unique<DenseRayCaster>(*room_);
    }
  }
  RayHit cast(const Vector3d& o, const Vector3d& d, const CastQuery& q = Q()) const {
    return caster_->cast(o, d.normalized(), q);
  }
  void expectHit(const RayHit& h, HitKind kind, const Vector3i& voxel, double range) const {
    EXPECT_EQ(static_cast<int>(h.kind), static_cast<int>(kind)) << caster_->name();
    EXPECT_EQ(h.voxel, voxel) << caster_->name();
    EXPECT_NEAR(h.range_m, range, 1e-4) << caster_->name();
  }
  std::unique_ptr<StateGrid> room_;
  std::unique_ptr<octomap::OcTree> tree_;
  std::unique_ptr<RayCaster> caster_;
};

using CasterKinds = ::testing::Types<DenseKind, OctomapKind, SkipKind>;
TYPED_TEST_SUITE(CasterTest, CasterKinds);

TYPED_TEST(CasterTest, AxisAlignedRaysHitWallsAndPillar) {
  const Vector3d c = P(10.5, 10.5, 10.5);
  this->expectHit(this->cast(c, {1, 0, 0}), HitKind::Occupied, {59, 10, 10}, 4.9);
  this->expectHit(this->cast(c, {-1, 0, 0}), HitKind::Occupied, {0, 10, 10}, 1.0);
  this->expectHit(this->cast(c, {0, 1, 0}), HitKind::Occupied, {10, 39, 10}, 2.9);
  this->expectHit(this->cast(c, {0, -1, 0}), HitKind::Occupied, {10, 0, 10}, 1.0);
  this->expectHit(this->cast(c, {0, 0, 1}), HitKind::Occupied, {10, 10, 29}, 1.9);
  this->expectHit(this->cast(c, {0, 0, -1}), HitKind::Occupied, {10, 10, 0}, 1.0);
  // The pillar (i 30-31, j 20-21) from both sides.
  this->expectHit(this->cast(P(10.5, 20.5, 10.5), {1, 0, 0}), HitKind::Occupied, {30, 20, 10}, 2.0);
  this->expectHit(this->cast(P(40.5, 21.5, 5.5), {-1, 0, 0}), HitKind::Occupied, {31, 21, 5}, 0.9);
  // Off-centre origin (same voxels, range to the hit voxel's centre).
  this->expectHit(this->cast(P(10.2, 10.7, 10.1), {1, 0, 0}), HitKind::Occupied, {59, 10, 10},
                  0.1 * Vector3d(49.3, -0.2, 0.4).norm());
}

TYPED_TEST(CasterTest, DiagonalRaysHitHandComputedVoxels) {
  // (1,1,0) from (10.2, 10.5, 10.5): y = x + 0.3 reaches the wall j = 39 at x = 38.7.
  this->expectHit(this->cast(P(10.2, 10.5, 10.5), {1, 1, 0}), HitKind::Occupied, {38, 39, 10},
                  0.1 * std::hypot(28.3, 29.0));
  // (1,1,0) from (20.2, 10.5, 10.5): y = x - 9.7 enters i = 30 at y = 20.3, the pillar voxel (30, 20).
  this->expectHit(this->cast(P(20.2, 10.5, 10.5), {1, 1, 0}), HitKind::Occupied, {30, 20, 10},
                  0.1 * std::hypot(10.3, 10.0));
  // (1,1,1) from (10.2, 10.5, 10.8): z reaches the roof k = 29 at s = 18.2, x = 28.4, y = 28.7.
  this->expectHit(this->cast(P(10.2, 10.5, 10.8), {1, 1, 1}), HitKind::Occupied, {28, 28, 29},
                  0.1 * Vector3d(18.3, 18.0, 18.7).norm());
  // (1,0,-1) from (10.3, 10.5, 10.8): z reaches the floor (z = 1) at s = 9.8, x = 20.1.
  this->expectHit(this->cast(P(10.3, 10.5, 10.8), {1, 0, -1}), HitKind::Occupied, {20, 10, 0},
                  0.1 * Vector3d(10.2, 0.0, -10.3).norm());
  // (-1,-2,0) from (20.5, 30.5, 10.5): y = 30.5 - 2 s, x = 20.5 - s; y reaches 1 at s = 14.75,
  // x = 5.75: the wall j = 0 at (5, 0).
  this->expectHit(this->cast(P(20.5, 30.5, 10.5), {-1, -2, 0}), HitKind::Occupied, {5, 0, 10},
                  0.1 * std::hypot(15.0, 30.0));
}

TYPED_TEST(CasterTest, OriginInsideOccupiedVoxelIsHitAtRangeZero) {
  for (bool stop : {false, true}) {
    this->expectHit(this->cast(P(0.5, 10.5, 10.5), {1, 0, 0}, Q(60, stop)), HitKind::Occupied, {0, 10, 10}, 0.0);
    this->expectHit(this->cast(P(30.7, 21.2, 3.3), {0, 0, 1}, Q(60, stop)), HitKind::Occupied, {30, 21, 3}, 0.0);
  }
}

TYPED_TEST(CasterTest, MaxRangeStopsBeforeFartherVoxels) {
  const Vector3d c = P(10.5, 10.5, 10.5);
  // The wall voxel centre is 4.9 m away.
  this->expectHit(this->cast(c, {1, 0, 0}, Q(4.95)), HitKind::Occupied, {59, 10, 10}, 4.9);
  EXPECT_EQ(this->cast(c, {1, 0, 0}, Q(4.85)).kind, HitKind::MaxRange);
  // The reported voxel is the first one whose centre lies beyond the range: (41, 10, 10) at 3.1 m.
  this->expectHit(this->cast(c, {1, 0, 0}, Q(3.05)), HitKind::MaxRange, {41, 10, 10}, 3.1);
  // The origin voxel itself is always tested.
  this->expectHit(this->cast(P(0.5, 10.5, 10.5), {1, 0, 0}, Q(0.01)), HitKind::Occupied, {0, 10, 10}, 0.0);
  this->expectHit(this->cast(c, {0, 0, -1}, Q(0.01)), HitKind::MaxRange, {10, 10, 9}, 0.1);
}

TYPED_TEST(CasterTest, UnknownStopsOnlyWhenAsked) {
  // The unknown block starts at i = 45.
  const Vector3d a = P(10.5, 33.5, 10.5);
  this->expectHit(this->cast(a, {1, 0, 0}, Q(60, true)), HitKind::Unknown, {45, 33, 10}, 3.5);
  this->expectHit(this->cast(a, {1, 0, 0}, Q(60, false)), HitKind::Occupied, {59, 33, 10}, 4.9);
  // Unknown beyond the range is MaxRange.
  EXPECT_EQ(this->cast(a, {1, 0, 0}, Q(3.0, true)).kind, HitKind::MaxRange);
  // An origin inside the unknown block.
  const Vector3d b = P(50.5, 34.5, 10.5);
  this->expectHit(this->cast(b, {1, 0, 0}, Q(60, true)), HitKind::Unknown, {50, 34, 10}, 0.0);
  this->expectHit(this->cast(b, {1, 0, 0}, Q(60, false)), HitKind::Occupied, {59, 34, 10}, 0.9);
  // (1,1,0) from (30.5, 25.2, 10.5): y = x - 5.3 would need x >= 45 with y < 38 to enter the block,
  // which never happens; it passes beside it and hits the wall j = 39 at x = 44.3.
  this->expectHit(this->cast(P(30.5, 25.2, 10.5), {1, 1, 0}, Q(60, true)), HitKind::Occupied, {44, 39, 10},
                  0.1 * std::hypot(14.0, 14.3));
  // (1,1,0) from (40.5, 30.2, 10.5): y = x - 10.3 enters i = 45 at y = 34.7: unknown (45, 34).
  this->expectHit(this->cast(P(40.5, 30.2, 10.5), {1, 1, 0}, Q(60, true)), HitKind::Unknown, {45, 34, 10},
                  0.1 * std::hypot(5.0, 4.3));
}

TYPED_TEST(CasterTest, RaysThroughTheHoleLeaveTheMap) {
  for (bool stop : {false, true}) {
    const RayHit h = this->cast(P(10.5, 6.5, 2.5), {1, 0, 0}, Q(60, stop));
    EXPECT_EQ(h.kind, HitKind::LeftMap) << this->caster_->name() << " stop " << stop;
    EXPECT_FALSE(this->room_->geometry().contains(h.voxel));
  }
  // Range shorter than the way out: MaxRange inside the room.
  EXPECT_EQ(this->cast(P(10.5, 6.5, 2.5), {1, 0, 0}, Q(2.0)).kind, HitKind::MaxRange);
}

TYPED_TEST(CasterTest, OriginsOutsideTheGrid) {
  // From 0.47 m west of the grid along +x: the first voxel entered is the wall (0, 10, 10).
  this->expectHit(this->cast(P(-4.7, 10.5, 10.5), {1, 0, 0}), HitKind::Occupied, {0, 10, 10}, 0.52);
  // From outside the east wall through the hole to the west wall.
  this->expectHit(this->cast(P(65.5, 6.5, 2.5), {-1, 0, 0}), HitKind::Occupied, {0, 6, 2}, 6.5);
  // Pointing away from the grid.
  EXPECT_EQ(this->cast(P(-4.7, 10.5, 10.5), {-1, 0, 0}).kind, HitKind::LeftMap);
  EXPECT_EQ(this->cast(P(-4.7, 10.5, 10.5), {0, 0, 1}).kind, HitKind::LeftMap);
}

TYPED_TEST(CasterTest, CastManyEqualsRepeatedCast) {
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.f, 1.f);
  std::vector<Eigen::Vector3f> dirs;
  for (int i = 0; i < 2000; ++i) dirs.push_back(Eigen::Vector3f(n(rng), n(rng), n(rng)).normalized());
  const Vector3d o = P(20.3, 15.7, 12.1);
  for (bool stop : {false, true}) {
    std::vector<RayHit> many;
    this->caster_->castMany(o, dirs, Q(3.0, stop), many);
    ASSERT_EQ(many.size(), dirs.size());
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const RayHit one = this->caster_->cast(o, dirs[i].cast<double>(), Q(3.0, stop));
      ASSERT_EQ(many[i].kind, one.kind) << i;
      ASSERT_EQ(many[i].voxel, one.voxel) << i;
      ASSERT_FLOAT_EQ(many[i].range_m, one.range_m) << i;
    }
  }
}

// A random box world (occupied and unknown boxes in free space) at 0.1 m, origin off zero.
std::unique_ptr<StateGrid> randomWorld(std::uint32_t seed) {
  GridGeometry g;
  g.origin = Vector3d(-2.0, 1.0, -0.5);
  g.resolution = 0.1;
  g.size = Vector3i(80, 60, 40);
  auto s = std::make_unique<StateGrid>(g, VoxelState::Free);
  std::mt19937 rng(seed);
  auto box = [&](VoxelState st, int max_edge) {
    std::uniform_int_distribution<int> e(1, max_edge);
    const Vector3i size(e(rng), e(rng), e(rng));
    Vector3i lo;
    for (int a = 0; a < 3; ++a) lo[a] = std::uniform_int_distribution<int>(0, g.size[a] - 1)(rng);
    for (int k = lo.z(); k < std::min(lo.z() + size.z(), g.size.z()); ++k)
      for (int j = lo.y(); j < std::min(lo.y() + size.y(), g.size.y()); ++j)
        for (int i = lo.x(); i < std::min(lo.x() + size.x(), g.size.x()); ++i) s->set({i, j, k}, st);
  };
  for (int b = 0; b < 60; ++b) box(VoxelState::Occupied, 8);
  for (int b = 0; b < 15; ++b) box(VoxelState::Unknown, 10);
  return s;
}

bool sameHit(const RayHit& a, const RayHit& b) {
  if (a.kind != b.kind) return false;
  return a.kind == HitKind::LeftMap || a.voxel == b.voxel;
}

}  // namespace

TEST(RaycastAgreement, DenseMatchesOctomapOnRandomRays) {
  const auto world = randomWorld(42);
  const auto tree = toOctree(*world);
  const DenseRayCaster dense(*world);
  const OctomapRayCaster octo(*tree, world->geometry());
  const auto& g = world->geometry();
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  int same = 0, kinds[4] = {0, 0, 0, 0};
  const int total = 10000;
  for (int r = 0; r < total; ++r) {
    Vector3d o;
    for (int a = 0; a < 3; ++a) o[a] = g.origin[a] + u01(rng) * g.size[a] * g.resolution;
    const Vector3d d = Vector3d(n(rng), n(rng), n(rng)).normalized();
    const CastQuery q = Q(0.5 + 11.5 * u01(rng), r % 2 == 0);
    const RayHit a = dense.cast(o, d, q), b = octo.cast(o, d, q);
    if (sameHit(a, b)) {
      ++same;
      if (a.kind != HitKind::LeftMap) {
        EXPECT_NEAR(a.range_m, b.range_m, 1e-3);
      }
    }
    ++kinds[static_cast<int>(a.kind)];
  }
  const double agreement = static_cast<double>(same) / total;
  EXPECT_GE(agreement, 0.995);
  std::printf("dense vs octomap: %d of %d random rays agree\n", same, total);
  // The world exercises every outcome.
  for (int k = 0; k < 4; ++k) EXPECT_GT(kinds[k], 100) << "kind " << k;
  RecordProperty("agreement", std::to_string(agreement));
}

TEST(RaycastAgreement, AxisAlignedAndCentredRaysAgreeExactly) {
  // Rays from voxel centres along axes and exact diagonals: ties between tMax values everywhere,
  // decided by castRay's tie rule.
  const auto world = randomWorld(5);
  const auto tree = toOctree(*world);
  const DenseRayCaster dense(*world);
  const OctomapRayCaster octo(*tree, world->geometry());
  const auto& g = world->geometry();
  std::mt19937 rng(99);
  int same = 0, total = 0;
  for (int r = 0; r < 400; ++r) {
    Vector3i v;
    for (int a = 0; a < 3; ++a) v[a] = std::uniform_int_distribution<int>(0, g.size[a] - 1)(rng);
    const Vector3d o = g.center(v);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          if (!dx && !dy && !dz) continue;
          const Vector3d d = Vector3d(dx, dy, dz).normalized();
          const CastQuery q = Q(8.0, r % 2 == 0);
          same += sameHit(dense.cast(o, d, q), octo.cast(o, d, q));
          ++total;
        }
  }
  // The dense caster reproduces castRay's arithmetic, ties included: all agree.
  EXPECT_EQ(same, total);
  std::printf("dense vs octomap: %d of %d centred axis/diagonal rays agree\n", same, total);
}

TEST(RaycastAgreement, NearlyDiagonalRaysAgree) {
  // Directions whose tDeltas are equal or differ by rounding only: the dense caster's round
  // structure needs its guard there.
  const auto world = randomWorld(11);
  const auto tree = toOctree(*world);
  const DenseRayCaster dense(*world);
  const OctomapRayCaster octo(*tree, world->geometry());
  const auto& g = world->geometry();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double eps[] = {0.0, 1e-16, 1e-15, 1e-12, 1e-9, 1e-6};
  int same = 0, total = 0;
  for (int r = 0; r < 3000; ++r) {
    Vector3d o;
    for (int a = 0; a < 3; ++a) o[a] = g.origin[a] + (5 + u01(rng) * (g.size[a] - 10)) * g.resolution;
    if (r % 3 == 0) o = g.center(g.voxelOf(o));  // exact ties from voxel centres
    const double e = eps[r % 6];
    Vector3d d(r & 8 ? -1.0 : 1.0, (r & 16 ? -1.0 : 1.0) * (1.0 + e), r % 5 == 0 ? 0.0 : (r & 32 ? -1.0 : 1.0) * (1.0 - e));
    const CastQuery q = Q(9.0, r % 2 == 0);
    const RayHit a = dense.cast(o, d.normalized(), q), b = octo.cast(o, d.normalized(), q);
    same += sameHit(a, b);
    ++total;
  }
  EXPECT_EQ(same, total);
  std::printf("dense vs octomap: %d of %d nearly diagonal rays agree\n", same, total);
}

namespace {
// Directions for the castMany tests: random ones mixed with the edge cases of the traversal (axes,
// exact and nearly exact diagonals whose tDeltas tie, a zero vector, tiny components), shuffled so
// that consecutive rays change major axis.
std::vector<Eigen::Vector3f> mixedDirections(std::uint32_t seed, int n_random) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.f, 1.f);
  std::vector<Eigen::Vector3f> dirs;
  for (int i = 0; i < n_random; ++i) dirs.push_back(Eigen::Vector3f(n(rng), n(rng), n(rng)).normalized());
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        dirs.push_back(Eigen::Vector3f(dx, dy, dz).normalized());  // includes the zero vector (0, 0, 0)
        dirs.push_back(Eigen::Vector3f(dx, dy * (1.f + 1e-7f), dz * (1.f - 1e-7f)).normalized());
        dirs.push_back(Eigen::Vector3f(dx + 1e-6f, dy, dz + 1e-30f).normalized());
      }
  std::shuffle(dirs.begin(), dirs.end(), rng);
  return dirs;
}
}  // namespace

TEST(DenseRayCaster, CastManyMatchesOctomapAndCastOnRandomAndEdgeRays) {
  // castMany runs rays side by side in SIMD lanes (2, 4 or 8) with its own hit and hand-over
  // paths; at every width it must give castRay's hits for origins inside the grid, and exactly
  // cast()'s results everywhere (origins outside the grid, on voxel borders and on the box faces
  // included).
  for (const std::uint32_t seed : {42u, 9u}) {
    const auto world = randomWorld(seed);
    const auto tree = toOctree(*world);
    const DenseRayCaster dense(*world);
    const OctomapRayCaster octo(*tree, world->geometry());
    const auto& g = world->geometry();
    std::mt19937 rng(seed + 1);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const auto dirs = mixedDirections(seed, 3000);
    std::size_t checked = 0, same_octo = 0, inside_rays = 0, kinds[4] = {0, 0, 0, 0};
    for (int k = 0; k < 24; ++k) {
      Vector3d o;
      for (int a = 0; a < 3; ++a) o[a] = g.origin[a] + (u01(rng) * 1.2 - 0.1) * g.size[a] * g.resolution;
      if (k % 6 == 1) o = g.center(g.voxelOf(o));                             // a voxel centre (ties)
      if (k % 6 == 2) o = g.origin + Vector3d(1.0, 1.3, 0.7);                 // on voxel borders
      if (k % 6 == 3) o.x() = g.origin.x() + g.size.x() * g.resolution;      // on the box's face
      const CastQuery q = Q(k % 4 == 0 ? 60.0 : 0.5 + 11.5 * u01(rng), k % 2 == 0);
      // Every lane width this CPU has (8 and 4 run as 2 or 4 where AVX-512 or AVX2 is missing).
      std::vector<RayHit> many[3];
      for (int w = 0; w < 3; ++w) {
        const int previous = ess::raycast::detail::setCastManyLanes(8 >> w);
        dense.castMany(o, dirs, q, many[w]);
        ess::raycast::detail::setCastManyLanes(previous);
        ASSERT_EQ(many[w].size(), dirs.size());
      }
      const bool inside = g.contains(g.voxelOf(o)) && world->at(g.voxelOf(o)) != VoxelState::Occupied;
      for (std::size_t i = 0; i < dirs.size(); ++i) {
        const RayHit one = dense.cast(o, dirs[i].cast<double>(), q);
        for (int w = 0; w < 3; ++w) {
          ASSERT_EQ(many[w][i].kind, one.kind) << "lanes " << (8 >> w) << " origin " << k << " ray " << i;
          ASSERT_EQ(many[w][i].voxel, one.voxel) << "lanes " << (8 >> w) << " origin " << k << " ray " << i;
          ASSERT_FLOAT_EQ(many[w][i].range_m, one.range_m) << "lanes " << (8 >> w) << " origin " << k << " ray " << i;
        }
        ++checked;
        ++kinds[static_cast<int>(one.kind)];
        if (inside && dirs[i].squaredNorm() > 0.f) {
          ++inside_rays;
          same_octo += sameHit(many[0][i], octo.cast(o, dirs[i].cast<double>(), q));
        }
      }
    }
    EXPECT_EQ(checked, 24 * dirs.size());
    EXPECT_GT(inside_rays, 20000u);
    EXPECT_EQ(same_octo, inside_rays) << "seed " << seed;
    for (int k = 0; k < 4; ++k) EXPECT_GT(kinds[k], 200u) << "seed " << seed << " kind " << k;
  }
}

TEST(DenseRayCaster, CastManyOnFewRaysAndEmptyInput) {
  // One, two and three rays (lanes left alone at the end), and none.
  const auto room = makeRoom();
  const DenseRayCaster c(*room);
  const Vector3d o = P(10.5, 10.5, 10.5);
  std::vector<RayHit> out(5);
  c.castMany(o, {}, Q(), out);
  EXPECT_TRUE(out.empty());
  const std::vector<Eigen::Vector3f> d = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}};
  for (std::size_t n = 1; n <= d.size(); ++n) {
    c.castMany(o, std::vector<Eigen::Vector3f>(d.begin(), d.begin() + n), Q(), out);
    ASSERT_EQ(out.size(), n);
    EXPECT_EQ(out[0].voxel, Vector3i(59, 10, 10));
    if (n > 1) {
      EXPECT_EQ(out[1].voxel, Vector3i(10, 0, 10));
    }
    if (n > 2) {
      EXPECT_EQ(out[2].voxel, Vector3i(10, 10, 29));
    }
  }
}

TEST(SkipRayCaster, SameHitsAsDenseOnRandomRays) {
  // A sparse world (far jumps) and the dense one of the agreement tests; origins also outside.
  for (const std::uint32_t seed : {42u, 7u}) {
    const auto world = randomWorld(seed);
    if (seed == 7u)  // thin out: keep one voxel in 8 of the boxes
      for (auto& b : world->data()) b = (&b - world->data().data()) % 8 ? 0 : b;
    const DenseRayCaster dense(*world);
    const SkipRayCaster skip(*world);
    const auto& g = world->geometry();
    std::mt19937 rng(100 + seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::normal_distribution<double> n(0.0, 1.0);
    int same = 0, kinds[4] = {0, 0, 0, 0};
    const int total = 20000;
    for (int r = 0; r < total; ++r) {
      Vector3d o;
      for (int a = 0; a < 3; ++a) o[a] = g.origin[a] + (u01(rng) * 1.2 - 0.1) * g.size[a] * g.resolution;
      const Vector3d d = Vector3d(n(rng), n(rng), n(rng)).normalized();
      const CastQuery q = Q(0.5 + 11.5 * u01(rng), r % 2 == 0);
      const RayHit a = skip.cast(o, d, q), b = dense.cast(o, d, q);
      same += a.kind == b.kind && a.voxel == b.voxel && std::fabs(a.range_m - b.range_m) < 1e-5f;
      ++kinds[static_cast<int>(b.kind)];
    }
    // Different hits need a tie broken differently by rounding: none on random rays.
    EXPECT_EQ(same, total) << "seed " << seed;
    for (int k = 0; k < 4; ++k) EXPECT_GT(kinds[k], 50) << "seed " << seed << " kind " << k;
  }
}

TEST(SkipRayCaster, CentredAxisAndDiagonalRaysAgreeWithOctomap) {
  // Exact ties everywhere: the jump's recomputed tMax may round apart from castRay's sums on
  // rational diagonals; the agreement must stay at the benchmark's bar.
  const auto world = randomWorld(5);
  for (auto& b : world->data()) b = (&b - world->data().data()) % 97 ? 0 : b;  // sparse: jumps happen
  const auto tree = toOctree(*world);
  const SkipRayCaster skip(*world);
  const OctomapRayCaster octo(*tree, world->geometry());
  const auto& g = world->geometry();
  std::mt19937 rng(99);
  int same = 0, total = 0;
  for (int r = 0; r < 400; ++r) {
    Vector3i v;
    for (int a = 0; a < 3; ++a) v[a] = std::uniform_int_distribution<int>(0, g.size[a] - 1)(rng);
    const Vector3d o = g.center(v);
    for (int dx = -2; dx <= 2; ++dx)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          if (!dx && !dy && !dz) continue;
          const Vector3d d = Vector3d(dx, dy, dz).normalized();
          const CastQuery q = Q(8.0, r % 2 == 0);
          same += sameHit(skip.cast(o, d, q), octo.cast(o, d, q));
          ++total;
        }
  }
  const double agreement = static_cast<double>(same) / total;
  EXPECT_GE(agreement, 0.995);
  std::printf("skip vs octomap: %d of %d centred axis/diagonal rays agree\n", same, total);
}

TEST(SkipRayCaster, DistanceFieldIsTheChessboardDistance) {
  const auto world = randomWorld(3);
  for (auto& b : world->data()) b = (&b - world->data().data()) % 211 ? 0 : b;
  const SkipRayCaster skip(*world);
  const auto& g = world->geometry();
  std::vector<Vector3i> stop[2];
  for (int k = 0; k < g.size.z(); ++k)
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i) {
        const auto st = world->at({i, j, k});
        if (st == VoxelState::Occupied) stop[0].push_back({i, j, k});
        if (st != VoxelState::Free) stop[1].push_back({i, j, k});
      }
  ASSERT_FALSE(stop[0].empty());
  ASSERT_GT(stop[1].size(), stop[0].size());
  std::mt19937 rng(8);
  for (int u = 0; u < 2; ++u) {
    const auto& D = skip.distances(u == 1);
    int checked = 0, far = 0;
    for (int r = 0; r < 300; ++r) {
      Vector3i v;
      for (int a = 0; a < 3; ++a) v[a] = std::uniform_int_distribution<int>(0, g.size[a] - 1)(rng);
      int best = 255;
      for (const auto& s : stop[u]) best = std::min(best, (s - v).cwiseAbs().maxCoeff());
      ASSERT_EQ(static_cast<int>(D[g.index(v)]), best) << v.transpose() << " unknown " << u;
      ++checked;
      far += best >= 3;
    }
    EXPECT_GT(far, 100);  // jumps are possible in this world
    EXPECT_EQ(checked, 300);
  }
}

TEST(SkipRayCaster, RefreshSeesAChangedGrid) {
  auto room = makeRoom();
  SkipRayCaster c(*room);
  const Vector3d o = P(10.5, 10.5, 10.5);
  EXPECT_EQ(c.cast(o, Vector3d::UnitX(), Q()).voxel, Vector3i(59, 10, 10));  // the far wall
  room->set({20, 10, 10}, VoxelState::Occupied);
  EXPECT_EQ(c.cast(o, Vector3d::UnitX(), Q()).voxel, Vector3i(59, 10, 10));  // a stale field jumps over it
  c.refresh();
  const RayHit h = c.cast(o, Vector3d::UnitX(), Q());
  EXPECT_EQ(h.kind, HitKind::Occupied);
  EXPECT_EQ(h.voxel, Vector3i(20, 10, 10));
  EXPECT_EQ(c.name(), "skip-dda");
}

TEST(DenseRayCaster, DirectionNeedNotBeUnit) {
  const auto room = makeRoom();
  const DenseRayCaster c(*room);
  const RayHit a = c.cast(P(10.2, 10.5, 10.5), Vector3d(1, 1, 0).normalized(), Q());
  const RayHit b = c.cast(P(10.2, 10.5, 10.5), Vector3d(3, 3, 0), Q());
  EXPECT_EQ(a.voxel, b.voxel);
  EXPECT_FLOAT_EQ(a.range_m, b.range_m);
  EXPECT_EQ(c.name(), "dense-dda");
  EXPECT_EQ(c.geometry().size, room->geometry().size);
}

TEST(DenseRayCaster, EmptyGridAndZeroDirection) {
  GridGeometry g;
  g.resolution = 0.1;
  const StateGrid empty(g, VoxelState::Free);
  const DenseRayCaster c(empty);
  EXPECT_EQ(c.cast({0.05, 0.05, 0.05}, {1, 0, 0}, Q()).kind, HitKind::LeftMap);
  const auto room = makeRoom();
  const DenseRayCaster r(*room);
  EXPECT_EQ(r.cast(P(10.5, 10.5, 10.5), {0, 0, 0}, Q()).kind, HitKind::MaxRange);
  EXPECT_EQ(r.cast(P(-5.5, 10.5, 10.5), {0, 0, 0}, Q()).kind, HitKind::LeftMap);
}

TEST(ScannerModel, PresetsAreValid) {
  const auto t = ScannerModel::terrestrial();
  EXPECT_NO_THROW(t.checkValid());
  EXPECT_DOUBLE_EQ(t.min_range_m, 0.6);
  EXPECT_DOUBLE_EQ(t.max_range_m, 60.0);
  EXPECT_DOUBLE_EQ(t.h_fov_deg, 360.0);
  EXPECT_DOUBLE_EQ(t.v_fov_deg, 300.0);
  EXPECT_EQ(t.polarRangeDeg(), std::make_pair(0.0, 150.0));
  const auto l = ScannerModel::lidar();
  EXPECT_NO_THROW(l.checkValid());
  EXPECT_DOUBLE_EQ(l.min_range_m, 0.3);
  EXPECT_DOUBLE_EQ(l.max_range_m, 50.0);
  EXPECT_DOUBLE_EQ(l.v_fov_deg, 90.0);
  EXPECT_EQ(l.polarRangeDeg(), std::make_pair(45.0, 135.0));
}

TEST(ScannerModel, CheckValidRejectsBadValues) {
  auto expectThrowNaming = [](ScannerModel m, const std::string& field) {
    try {
      m.checkValid();
      ADD_FAILURE() << "no throw for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  ScannerModel m = ScannerModel::terrestrial();
  m.h_res_deg = 0.0;
  expectThrowNaming(m, "h_res_deg");
  m = ScannerModel::terrestrial();
  m.v_res_deg = -0.1;
  expectThrowNaming(m, "v_res_deg");
  m = ScannerModel::terrestrial();
  m.min_range_m = 70.0;
  expectThrowNaming(m, "max_range_m");
  m = ScannerModel::lidar();
  m.h_fov_deg = 0.0;
  expectThrowNaming(m, "h_fov_deg");
  m = ScannerModel::lidar();
  m.h_fov_deg = 361.0;
  expectThrowNaming(m, "h_fov_deg");
  m = ScannerModel::lidar();
  m.v_fov_deg = 400.0;
  expectThrowNaming(m, "v_fov_deg");
  m = ScannerModel::lidar();
  m.min_range_m = -1.0;
  expectThrowNaming(m, "min_range_m");
  EXPECT_THROW(directionSet(m), std::invalid_argument);
}

namespace {
void expectUnitAndPolarRange(const std::vector<Eigen::Vector3f>& dirs, double phi_lo_deg, double phi_hi_deg) {
  double lo = 1e9, hi = -1e9;
  for (const auto& d : dirs) {
    ASSERT_NEAR(d.norm(), 1.0f, 1e-5f);
    const double phi = std::acos(std::clamp(static_cast<double>(d.z()), -1.0, 1.0)) * 180.0 / M_PI;
    lo = std::min(lo, phi);
    hi = std::max(hi, phi);
  }
  EXPECT_NEAR(lo, phi_lo_deg, 1e-3);
  EXPECT_NEAR(hi, phi_hi_deg, 1e-3);
}
}  // namespace

TEST(DirectionSet, UnitSphereIs360By181) {
  const auto s = unitSphere(1.0);
  ASSERT_EQ(s.size(), 360u * 181u);
  expectUnitAndPolarRange(s, 0.0, 180.0);
  // Rows of constant phi, theta fastest from -180 deg: the equator row (phi 90) starts at -x.
  const auto& d = s[90 * 360];
  EXPECT_NEAR(d.x(), -1.0f, 1e-6f);
  EXPECT_NEAR(d.z(), 0.0f, 1e-6f);
  EXPECT_NEAR(s[90 * 360 + 90].y(), -1.0f, 1e-6f);  // theta = -90 deg
  EXPECT_EQ(unitSphere(2.0).size(), 180u * 91u);
}

TEST(DirectionSet, ScannerPresets) {
  const auto t = directionSet(ScannerModel::terrestrial(1.0));
  EXPECT_EQ(t.size(), 360u * 151u);  // phi 0..150 by 1 deg
  expectUnitAndPolarRange(t, 0.0, 150.0);
  const auto l = directionSet(ScannerModel::lidar(1.0, 1.0));
  EXPECT_EQ(l.size(), 360u * 91u);  // phi 45..135
  expectUnitAndPolarRange(l, 45.0, 135.0);
  // Defaults: lidar 0.2 x 0.7 deg: 1800 columns, phi 45 + 0.7 r <= 135: 129 rows.
  EXPECT_EQ(directionSet(ScannerModel::lidar()).size(), 1800u * 129u);
  // OS0-128 pattern: 2048 x 128 beams over 90 deg.
  const auto os = directionSet(ScannerModel::lidar(360.0 / 2048, 90.0 / 127));
  EXPECT_EQ(os.size(), 2048u * 128u);
  expectUnitAndPolarRange(os, 45.0, 135.0);
  // A partial horizontal field of view: theta in [-45, 45) by 10 deg = 9 columns.
  ScannerModel m = ScannerModel::lidar(10.0, 45.0);
  m.h_fov_deg = 90.0;
  const auto p = directionSet(m);
  EXPECT_EQ(p.size(), 9u * 3u);
  for (const auto& d : p) {
    const double theta = std::atan2(d.y(), d.x()) * 180.0 / M_PI;
    EXPECT_GT(theta, -45.0 - 1e-4);
    EXPECT_LT(theta, 35.0 + 1e-4);
  }
}

TEST(StateGrid, FromVoxelGridAndCounts) {
  GridGeometry g;
  g.origin = Vector3d(0.2, -0.4, 0.0);
  g.resolution = 0.1;
  g.size = Vector3i(5, 4, 3);
  ess::world::VoxelGrid vg(g);
  vg.set({1, 2, 0}, 1);
  vg.set({4, 3, 2}, 1);
  const auto s = StateGrid::fromVoxelGrid(vg, VoxelState::Unknown);
  EXPECT_EQ(s.count(VoxelState::Occupied), 2u);
  EXPECT_EQ(s.count(VoxelState::Unknown), 58u);
  EXPECT_EQ(s.at({4, 3, 2}), VoxelState::Occupied);
  EXPECT_EQ(StateGrid::fromVoxelGrid(vg).count(VoxelState::Free), 58u);
}

TEST(StateGrid, OctreeRoundTripIsExact) {
  for (std::uint32_t seed : {1u, 2u}) {
    auto w = randomWorld(seed);
    // A large uniform free region and an all-occupied block, to get pruned leaves.
    for (int k = 0; k < 32; ++k)
      for (int j = 0; j < 32; ++j)
        for (int i = 0; i < 32; ++i) w->set({i, j, k}, i >= 16 && j >= 16 && k >= 16 ? VoxelState::Occupied : VoxelState::Free);
    const auto tree = toOctree(*w);
    const auto back = StateGrid::fromOctree(*tree, w->geometry());
    EXPECT_TRUE(back.data() == w->data());
    // Agrees with a search at every voxel centre.
    const auto& g = w->geometry();
    std::size_t mismatches = 0;
    for (int k = 0; k < g.size.z(); ++k)
      for (int j = 0; j < g.size.y(); ++j)
        for (int i = 0; i < g.size.x(); ++i) {
          const Vector3d c = g.center({i, j, k});
          const auto* n = tree->search(c.x(), c.y(), c.z());
          const VoxelState s = !n ? VoxelState::Unknown : tree->isNodeOccupied(n) ? VoxelState::Occupied : VoxelState::Free;
          mismatches += s != w->at({i, j, k});
        }
    EXPECT_EQ(mismatches, 0u);
    // Pruned: fewer leaves than known voxels.
    EXPECT_LT(tree->getNumLeafNodes(), w->count(VoxelState::Free) + w->count(VoxelState::Occupied));
  }
}

TEST(StateGrid, ToOctreeEqualsUpdateNodeThenPrune) {
  const auto w = randomWorld(4);
  const auto& g = w->geometry();
  octomap::OcTree naive(g.resolution);
  for (int k = 0; k < g.size.z(); ++k)
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i) {
        const VoxelState s = w->at({i, j, k});
        if (s == VoxelState::Unknown) continue;
        const Vector3d c = g.center({i, j, k});
        const octomap::OcTreeKey key = naive.coordToKey(c.x(), c.y(), c.z());
        naive.updateNode(key, s == VoxelState::Occupied ? naive.getClampingThresMaxLog() : naive.getClampingThresMinLog(),
                         true);
      }
  naive.updateInnerOccupancy();
  naive.prune();
  const auto tree = toOctree(*w);
  EXPECT_EQ(tree->size(), naive.size());
  EXPECT_EQ(tree->getNumLeafNodes(), naive.getNumLeafNodes());
  EXPECT_TRUE(*tree == naive);
}

TEST(StateGrid, FromOctreeOnAnUnalignedGridSearchesCentres) {
  octomap::OcTree tree(0.1);
  tree.updateNode(octomap::point3d(0.05f, 0.05f, 0.05f), true);
  tree.updateNode(octomap::point3d(0.15f, 0.05f, 0.05f), false);
  GridGeometry g;
  g.origin = Vector3d(0.0, 0.0, 0.0);
  g.resolution = 0.05;  // finer than the tree: each tree voxel holds 8 grid voxels
  g.size = Vector3i(6, 2, 2);
  const auto s = StateGrid::fromOctree(tree, g);
  EXPECT_EQ(s.count(VoxelState::Occupied), 8u);
  EXPECT_EQ(s.count(VoxelState::Free), 8u);
  EXPECT_EQ(s.count(VoxelState::Unknown), 8u);
}

TEST(OctomapRayCaster, RejectsMisalignedGeometry) {
  octomap::OcTree tree(0.1);
  GridGeometry g = roomGeometry();
  g.resolution = 0.2;
  EXPECT_THROW(OctomapRayCaster(tree, g), std::invalid_argument);
  g = roomGeometry();
  g.origin.x() = 0.05;
  EXPECT_THROW(OctomapRayCaster(tree, g), std::invalid_argument);
}
