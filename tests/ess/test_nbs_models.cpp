// NBS models (thesis Sec. 3.4.3, 3.6.1): dynamic model integration (operator filter, eraser),
// the approximated static model update, and the coverage scores S and S_M.
#include "ess/nbs/coverage.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/nbs/static_model.hpp"
#include "ess/pk/visibility.hpp"
#include "ess/raycast/ray_caster.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/world/primitives.hpp"
#include "ess/world/voxel_grid.hpp"

#include <octomap/OcTree.h>

#include "rooms.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

using namespace ess;
using raycast::StateGrid;
using raycast::VoxelState;

namespace {

world::GridGeometry geo(int nx, int ny, int nz, double res = 0.1, Eigen::Vector3d origin = Eigen::Vector3d::Zero()) {
  world::GridGeometry g;
  g.origin = origin;
  g.resolution = res;
  g.size = {nx, ny, nz};
  return g;
}

StateGrid copyOf(const StateGrid& s) {
  StateGrid c(s.geometry(), VoxelState::Unknown);
  c.data() = s.data();
  return c;
}

using ess::test::room;

// The voxels the segment a -> b crosses over a positive length (brute force over the grid, slab
// intersection per voxel), b's voxel excluded unless include_end. For a segment without exact
// ties this is the set an exact Amanatides-Woo walk visits.
std::set<std::size_t> exactSegmentVoxels(const world::GridGeometry& g, const Eigen::Vector3d& a,
                                         const Eigen::Vector3d& b, bool include_end) {
  std::set<std::size_t> out;
  const Eigen::Vector3i vb = g.voxelOf(b);
  for (int k = 0; k < g.size.z(); ++k)
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i) {
        const Eigen::Vector3i v(i, j, k);
        const Eigen::Vector3d lo = g.voxelMin(v), hi = lo + Eigen::Vector3d::Constant(g.resolution);
        double t0 = 0.0, t1 = 1.0;
        bool miss = false;
        for (int ax = 0; ax < 3 && !miss; ++ax) {
          const double d = b[ax] - a[ax];
          if (d == 0.0) {
            miss = !(a[ax] >= lo[ax] && a[ax] < hi[ax]);
            continue;
          }
          double ta = (lo[ax] - a[ax]) / d, tb = (hi[ax] - a[ax]) / d;
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        if (miss || !(t0 < t1)) continue;
        if (!include_end && v == vb) continue;
        out.insert(g.index(v));
      }
  return out;
}

std::set<std::size_t> voxelsIn(const StateGrid& s, VoxelState st) {
  std::set<std::size_t> out;
  for (std::size_t i = 0; i < s.data().size(); ++i)
    if (s.data()[i] == static_cast<std::uint8_t>(st)) out.insert(i);
  return out;
}

Eigen::Isometry3d poseAt(const Eigen::Vector3d& t, double yaw_deg = 0.0) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = t;
  return p;
}

nbs::CoverageCounts referenceCounts(const StateGrid& t, const StateGrid& m) {
  nbs::CoverageCounts c;
  for (std::size_t i = 0; i < t.data().size(); ++i) {
    const auto tv = static_cast<VoxelState>(t.data()[i]);
    const auto mv = static_cast<VoxelState>(m.data()[i]);
    if (tv == VoxelState::Occupied) {
      ++c.G_o;
      (mv == VoxelState::Occupied ? c.H_o : mv == VoxelState::Free ? c.M_o : c.U_o)++;
    } else if (tv == VoxelState::Free) {
      ++c.G_f;
      (mv == VoxelState::Occupied ? c.M_f : mv == VoxelState::Free ? c.H_f : c.U_f)++;
    } else {
      ++c.truth_unknown;
    }
  }
  return c;
}

void expectCountsEqual(const nbs::CoverageCounts& a, const nbs::CoverageCounts& b) {
  EXPECT_EQ(a.H_f, b.H_f);
  EXPECT_EQ(a.H_o, b.H_o);
  EXPECT_EQ(a.M_f, b.M_f);
  EXPECT_EQ(a.M_o, b.M_o);
  EXPECT_EQ(a.U_f, b.U_f);
  EXPECT_EQ(a.U_o, b.U_o);
  EXPECT_EQ(a.G_f, b.G_f);
  EXPECT_EQ(a.G_o, b.G_o);
  EXPECT_EQ(a.truth_unknown, b.truth_unknown);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Coverage (Sec. 3.6.1)

TEST(Coverage, HandMadeGridGivesTheTableCountsAndScores) {
  // 4 x 3 x 2 = 24 voxels in linear order. Truth: voxels 0-5 occupied, 6-23 free.
  // Measured: 0-2 occupied (H_o = 3), 3 free (M_o = 1), 4-5 unknown (U_o = 2),
  //           6-15 free (H_f = 10), 16-17 occupied (M_f = 2), 18-23 unknown (U_f = 6).
  const auto g = geo(4, 3, 2);
  StateGrid truth(g, VoxelState::Free), meas(g, VoxelState::Unknown);
  for (int i = 0; i < 6; ++i) truth.data()[i] = 1;
  for (int i : {0, 1, 2, 16, 17}) meas.data()[i] = 1;
  meas.data()[3] = 0;
  for (int i = 6; i <= 15; ++i) meas.data()[i] = 0;
  const auto c = nbs::compareModels(truth, meas);
  EXPECT_EQ(c.H_o, 3u);
  EXPECT_EQ(c.M_o, 1u);
  EXPECT_EQ(c.U_o, 2u);
  EXPECT_EQ(c.H_f, 10u);
  EXPECT_EQ(c.M_f, 2u);
  EXPECT_EQ(c.U_f, 6u);
  EXPECT_EQ(c.G_o, 6u);
  EXPECT_EQ(c.G_f, 18u);
  EXPECT_EQ(c.truth_unknown, 0u);
  // S = (3 + 0.01 * 10 - 2 - 1) / (6 + 0.01 * 18) = 0.1 / 6.18; S_M = (3 - 2) / 6.
  EXPECT_NEAR(nbs::similarityS(c), 0.1 / 6.18, 1e-12);
  EXPECT_NEAR(nbs::similaritySM(c), 1.0 / 6.0, 1e-12);
}

TEST(Coverage, PerfectEmptyAndInvertedModels) {
  const auto g = geo(5, 4, 3);
  StateGrid truth(g, VoxelState::Free);
  for (int i = 0; i < 60; i += 7) truth.data()[i] = 1;  // 9 occupied, 51 free
  const auto perfect = nbs::compareModels(truth, truth);
  EXPECT_DOUBLE_EQ(nbs::similarityS(perfect), 1.0);
  EXPECT_DOUBLE_EQ(nbs::similaritySM(perfect), 1.0);
  const StateGrid unknown(g, VoxelState::Unknown);
  const auto none = nbs::compareModels(truth, unknown);
  EXPECT_EQ(none.U_o, 9u);
  EXPECT_EQ(none.U_f, 51u);
  EXPECT_DOUBLE_EQ(nbs::similarityS(none), 0.0);
  EXPECT_DOUBLE_EQ(nbs::similaritySM(none), 0.0);
  // Everything wrong: occupied where free, free where occupied.
  StateGrid inv = copyOf(truth);
  for (auto& b : inv.data()) b = b ? 0 : 1;
  const auto bad = nbs::compareModels(truth, inv);
  EXPECT_EQ(bad.M_f, 51u);
  EXPECT_EQ(bad.M_o, 9u);
  EXPECT_NEAR(nbs::similarityS(bad), (0.0 - 51.0 - 9.0) / (9.0 + 0.51), 1e-12);
  EXPECT_NEAR(nbs::similaritySM(bad), -51.0 / 9.0, 1e-12);
  // No occupied truth: S_M undefined.
  const StateGrid all_free(g, VoxelState::Free);
  EXPECT_TRUE(std::isnan(nbs::similaritySM(nbs::compareModels(all_free, all_free))));
}

TEST(Coverage, MatchesAScalarReferenceOnARandomGrid) {
  // 37 x 29 x 13 = 13 949 voxels: several 255-step SIMD blocks and a scalar tail.
  const auto g = geo(37, 29, 13);
  StateGrid truth(g, VoxelState::Free), meas(g, VoxelState::Unknown);
  std::mt19937 rng(7);
  for (auto& b : truth.data()) b = (rng() % 10 == 0) ? 1 : 0;
  truth.data()[100] = 2;  // a stray unknown truth voxel: excluded
  for (auto& b : meas.data()) b = static_cast<std::uint8_t>(rng() % 3);
  expectCountsEqual(nbs::compareModels(truth, meas), referenceCounts(truth, meas));
}

TEST(Coverage, DifferentGeometriesThrow) {
  const StateGrid a(geo(4, 4, 4), VoxelState::Free), b(geo(4, 4, 5), VoxelState::Free);
  const StateGrid c(geo(4, 4, 4, 0.2), VoxelState::Free);
  const StateGrid d(geo(4, 4, 4, 0.1, Eigen::Vector3d(0.1, 0, 0)), VoxelState::Free);
  EXPECT_THROW(nbs::compareModels(a, b), std::invalid_argument);
  EXPECT_THROW(nbs::compareModels(a, c), std::invalid_argument);
  EXPECT_THROW(nbs::compareModels(a, d), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Segment walk

TEST(SegmentWalk, VisitsExactlyTheCrossedVoxelsInOrder) {
  const auto g = geo(24, 20, 16, 0.1, Eigen::Vector3d(-1.0, -0.5, 0.2));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(-1.5, 1.9), uy(-0.9, 1.9), uz(-0.2, 2.2);
  int inside_pairs = 0;
  for (int r = 0; r < 400; ++r) {
    const Eigen::Vector3d a(ux(rng), uy(rng), uz(rng)), b(ux(rng), uy(rng), uz(rng));
    for (const bool inc : {false, true}) {
      std::vector<std::size_t> seq;
      const std::size_t n = nbs::forEachVoxelOnSegment(g, a, b, inc, [&](std::size_t i) { seq.push_back(i); });
      ASSERT_EQ(n, seq.size());
      const std::set<std::size_t> got(seq.begin(), seq.end());
      ASSERT_EQ(got.size(), seq.size()) << "a voxel visited twice";
      ASSERT_EQ(got, exactSegmentVoxels(g, a, b, inc || !g.contains(g.voxelOf(b)))) << "ray " << r;
      // Consecutive voxels are face neighbours.
      for (std::size_t s = 1; s < seq.size(); ++s) {
        const long d = std::labs(static_cast<long>(seq[s]) - static_cast<long>(seq[s - 1]));
        ASSERT_TRUE(d == 1 || d == g.size.x() || d == static_cast<long>(g.size.x()) * g.size.y());
      }
      if (g.contains(g.voxelOf(a)) && g.contains(g.voxelOf(b))) {
        ++inside_pairs;
        const auto L1 = static_cast<std::size_t>((g.voxelOf(b) - g.voxelOf(a)).cwiseAbs().sum());
        EXPECT_EQ(n, inc ? L1 + 1 : L1);
      }
    }
  }
  EXPECT_GT(inside_pairs, 40);
}

// The radix sort of pass 1's (key, point) pairs against std::sort: keys that vary in few or all
// bytes (the truncated bit too), many duplicates, one key, and sizes 0 to 100 000.
TEST(DynamicModel, KeyedSortIsStdSortForIncreasingIndices) {
  std::mt19937_64 rng(5);
  std::vector<std::pair<std::uint64_t, std::uint32_t>> v, ref, scratch;
  for (const std::size_t n : {0, 1, 2, 3, 17, 256, 1000, 100000})
    for (const std::uint64_t mask : {0x0ULL, 0x3ULL, 0xFF00ULL, 0x8000000000000000ULL | 0x7FF00FF003FFULL, ~0ULL}) {
      const std::uint64_t base = rng();
      v.clear();
      for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t k = base ^ (rng() & mask);
        if (i > 0 && rng() % 3 == 0) k = v[rng() % i].first;  // a duplicate key
        v.emplace_back(k, static_cast<std::uint32_t>(i * 3 + 1));
      }
      ref = v;
      std::sort(ref.begin(), ref.end());
      nbs::detail::sortKeyedByIncreasingIndex(v, scratch);
      EXPECT_TRUE(v == ref) << n << " pairs, mask " << mask;
    }
}

TEST(SegmentWalk, AdvanceSumIsTheRunningSum) {
  const auto running = [](double t, double d, long n) {
    for (long i = 0; i < n; ++i) t += d;
    return t;
  };
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> lt(-14.0, 0.5), ld(-12.0, 0.0);
  std::uniform_int_distribution<long> un(0, 3000);
  int closed_form = 0;
  for (int r = 0; r < 20000; ++r) {
    const double t = std::pow(10.0, lt(rng)), d = std::pow(10.0, ld(rng));
    const long n = un(rng);
    const double want = running(t, d, n), got = nbs::detail::advanceSum(t, d, n);
    ASSERT_EQ(want, got) << std::hexfloat << "t " << t << " delta " << d << " n " << n;
    closed_form += n >= 256;  // below, advanceSum sums step by step
  }
  EXPECT_GT(closed_form, 15000);
  // Ties: delta exactly half-way between two multiples of the binade's ulp (rounds to even).
  for (int e = -20; e <= 0; ++e) {
    const double t = std::ldexp(1.0, e) * 1.25, u = std::ldexp(1.0, e - 52);
    for (const double k : {1.0, 3.0, 1000.0, 123456789.0}) {
      const double d = k * u + 0.5 * u;
      for (const long n : {1L, 2L, 3L, 7L, 100L, 300L, 5000L}) ASSERT_EQ(running(t, d, n), nbs::detail::advanceSum(t, d, n)) << e << " " << k << " " << n;
    }
  }
  // Zero, minus zero, a delta below half an ulp, and the first step of a walk.
  for (const double t : {0.0, -0.0, 1e-300, 0.75})
    for (const double d : {0.3, 1e-17, 1.0 / 3.0})
      for (const long n : {0L, 1L, 5L, 64L}) ASSERT_EQ(running(t, d, n), nbs::detail::advanceSum(t, d, n)) << t << " " << d << " " << n;
}

namespace {

// A mask of `g`'s 8^3 blocks, each marked with probability p.
nbs::BlockMask randomMask(const world::GridGeometry& g, double p, std::mt19937& rng) {
  nbs::BlockMask m;
  for (int ax = 0; ax < 3; ++ax) m.blocks[ax] = (g.size[ax] + 7) / 8;
  std::bernoulli_distribution mark(p);
  m.marked.resize(static_cast<std::size_t>(m.blocks[0] * m.blocks[1] * m.blocks[2]));
  for (auto& b : m.marked) b = mark(rng);
  return m;
}

bool inMarkedBlock(const world::GridGeometry& g, const nbs::BlockMask& m, std::size_t idx) {
  const long nx = g.size.x(), ny = g.size.y(), i = static_cast<long>(idx);
  const long x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
  return m.marked[static_cast<std::size_t>(((z / 8) * m.blocks[1] + y / 8) * m.blocks[0] + x / 8)] != 0;
}

}  // namespace

TEST(SegmentWalk, BlockDistancesAreTheChessboardDistancesToTheMarkedBlocks) {
  std::mt19937 rng(13);
  for (const double p : {0.002, 0.02, 0.2}) {
    nbs::BlockMask m = randomMask(geo(150, 97, 43), p, rng);
    m.setDistances();
    const long nx = m.blocks[0], ny = m.blocks[1], nz = m.blocks[2];
    for (long z = 0; z < nz; ++z)
      for (long y = 0; y < ny; ++y)
        for (long x = 0; x < nx; ++x) {
          long best = 255;
          for (long qz = 0; qz < nz; ++qz)
            for (long qy = 0; qy < ny; ++qy)
              for (long qx = 0; qx < nx; ++qx)
                if (m.marked[static_cast<std::size_t>((qz * ny + qy) * nx + qx)])
                  best = std::min(best, std::max({std::labs(qx - x), std::labs(qy - y), std::labs(qz - z)}));
          ASSERT_EQ(best, m.distance[static_cast<std::size_t>((z * ny + y) * nx + x)]) << x << " " << y << " " << z << " p " << p;
        }
  }
}

TEST(SegmentWalk, SkippingWalkVisitsTheMarkedBlocksVoxelsOfTheWalkInOrder) {
  // Sizes that are not multiples of the block edge; segments inside, across and outside the grid,
  // from voxel corners, along axes and diagonals (exact ties), long and short.
  const auto g = geo(61, 45, 27, 0.1, Eigen::Vector3d(-1.0, -0.5, 0.2));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-1.6, 5.5), uy(-0.9, 4.3), uz(-0.3, 3.1);
  std::size_t full_visits = 0, skip_visits = 0, marked_visits = 0;
  const double marked_fraction[] = {0.0, 0.01, 0.05, 0.3, 0.7, 1.0, 0.0, 0.01, 0.05, 0.3};
  for (int pass = 0; pass < 10; ++pass) {
    const double p = marked_fraction[pass];
    nbs::BlockMask mask = randomMask(g, p, rng);
    if (pass >= 6) mask.setDistances();  // the last four: jumps over unmarked cubes
    for (int r = 0; r < 1500; ++r) {
      Eigen::Vector3d a(ux(rng), uy(rng), uz(rng)), b(ux(rng), uy(rng), uz(rng));
      if (r % 5 == 1) b = a + Eigen::Vector3d(3.2, 3.2, (r % 3) * 0.8);              // 45 degrees in x-y
      if (r % 5 == 2) a = g.origin + 0.1 * Eigen::Vector3d(8.0, 16.0, 3.0) + Eigen::Vector3d(0, 0, 0.05);  // a block corner
      if (r % 5 == 3) b = Eigen::Vector3d(b.x(), a.y(), a.z());                        // along x
      if (r % 7 == 4) b = a + 1e-3 * (b - a);                                          // within a voxel or two
      if (r % 11 == 6) b = a + Eigen::Vector3d(3.2, 3.2 * (1.0 + std::pow(10.0, -8.0 - r % 6)), 1.6);  // near ties
      if (r % 13 == 7) a = g.origin + 0.1 * Eigen::Vector3d(16.0, 8.0, 8.0), b = a + Eigen::Vector3d(-1.6, 2.4, 0.8 * (1 + 1e-9));
      for (const bool inc : {false, true}) {
        std::vector<std::size_t> full, skip;
        const std::size_t nf = nbs::forEachVoxelOnSegment(g, a, b, inc, [&](std::size_t i) { full.push_back(i); });
        const std::size_t ns = nbs::forEachVoxelOnSegmentIn(g, mask, a, b, inc, [&](std::size_t i) { skip.push_back(i); });
        ASSERT_EQ(nf, ns) << "ray " << r << " p " << p;
        // skip is a subsequence of full holding every voxel of full in a marked block.
        std::size_t k = 0;
        for (const std::size_t v : full) {
          if (k < skip.size() && skip[k] == v) {
            ++k;
          } else {
            if (inMarkedBlock(g, mask, v)) {
              std::ostringstream os; os.precision(17);
              os << "a " << a.transpose() << " b " << b.transpose() << " inc " << inc << "\nfull:";
              for (auto x : full) os << " " << x << (inMarkedBlock(g, mask, x) ? "*" : "");
              os << "\nskip:"; for (auto x : skip) os << " " << x;
              FAIL() << os.str();
            }
          }
        }
        ASSERT_EQ(k, skip.size()) << "ray " << r << " p " << p << ": a voxel not on the walk, or out of order";
        full_visits += full.size();
        skip_visits += skip.size();
        for (const std::size_t v : full) marked_visits += inMarkedBlock(g, mask, v);
      }
    }
  }
  // It does skip: it visits little more than the marked blocks' voxels.
  EXPECT_LT(skip_visits, full_visits * 3 / 4);
  EXPECT_LT(skip_visits, marked_visits + full_visits / 10);
}

// ---------------------------------------------------------------------------------------------
// Dynamic model (Sec. 3.4.3)

TEST(DynamicModel, StartsUnknownAndASingleRayFreesExactlyItsSegment) {
  const auto g = geo(40, 30, 20);
  nbs::DynamicModel m(g);
  EXPECT_EQ(m.grid().count(VoxelState::Unknown), g.numVoxels());
  const Eigen::Vector3d o(0.537, 0.512, 0.493);
  const Eigen::Vector3f p(3.213f, 1.771f, 1.287f);
  const auto st = m.integrateScan(poseAt(o), {p});
  const Eigen::Vector3i ve = g.voxelOf(p.cast<double>());
  EXPECT_EQ(m.grid().at(ve), VoxelState::Occupied);
  EXPECT_EQ(m.grid().count(VoxelState::Occupied), 1u);
  const auto expected_free = exactSegmentVoxels(g, o, p.cast<double>(), false);
  EXPECT_EQ(voxelsIn(m.grid(), VoxelState::Free), expected_free);
  EXPECT_EQ(st.scan_index, 1u);
  EXPECT_FALSE(st.eraser_ran);
  EXPECT_EQ(st.points_in, 1u);
  EXPECT_EQ(st.points_used, 1u);
  EXPECT_EQ(st.rays_cast, 1u);
  EXPECT_EQ(st.endpoint_voxels, 1u);
  EXPECT_EQ(st.voxels_occupied, 1u);
  EXPECT_EQ(st.voxels_freed, expected_free.size());
  EXPECT_EQ(st.voxel_steps, expected_free.size());
}

TEST(DynamicModel, PointsBeyondMaxRangeGiveFreeSpaceOnly) {
  const auto g = geo(60, 30, 20);
  nbs::DynamicModel m(g);
  const Eigen::Vector3d o(0.537, 0.512, 0.493);
  const Eigen::Vector3f p(5.213f, 2.171f, 1.687f);  // about 4.9 m away
  nbs::IntegrateOptions opt;
  opt.max_range_m = 2.0;
  const auto st = m.integrateScan(poseAt(o), {p}, opt);
  EXPECT_EQ(st.points_max_range, 1u);
  EXPECT_EQ(st.points_used, 0u);
  EXPECT_EQ(st.voxels_occupied, 0u);
  EXPECT_EQ(m.grid().count(VoxelState::Occupied), 0u);
  const Eigen::Vector3d dir = (p.cast<double>() - o).normalized();
  const Eigen::Vector3d end = o + 2.0 * dir;
  const auto expected_free = exactSegmentVoxels(g, o, end, false);
  EXPECT_EQ(voxelsIn(m.grid(), VoxelState::Free), expected_free);
  // Nothing beyond the range is touched.
  for (const std::size_t i : voxelsIn(m.grid(), VoxelState::Free)) {
    const Eigen::Vector3i v(static_cast<int>(i % 60), static_cast<int>((i / 60) % 30), static_cast<int>(i / 1800));
    EXPECT_LE((g.center(v) - o).norm(), 2.0 + g.resolution);
  }
  EXPECT_EQ(m.grid().at(g.voxelOf(p.cast<double>())), VoxelState::Unknown);
}

TEST(DynamicModel, OperatorFilterDropsExactlyTheRearSectorNearPoints) {
  const auto g = geo(80, 80, 30, 0.1, Eigen::Vector3d(-4, -4, -1));
  const double yaw = 30.0;  // heading 30 deg, rear axis 210 deg
  const Eigen::Vector3d o(0.03, 0.02, 1.01);
  auto at = [&](double angle_deg, double r_xy) {
    const double a = angle_deg * M_PI / 180.0;
    return Eigen::Vector3f(static_cast<float>(o.x() + r_xy * std::cos(a)), static_cast<float>(o.y() + r_xy * std::sin(a)),
                           static_cast<float>(o.z() - 0.5));
  };
  const std::vector<Eigen::Vector3f> dropped = {at(210, 1.9), at(210 - 29, 1.9), at(210 + 29, 1.9),
                                                at(210, 0.3)};
  const std::vector<Eigen::Vector3f> kept = {at(210, 2.1), at(30, 1.9), at(210 + 31, 1.9), at(210 - 31, 1.9),
                                             at(120, 1.0)};
  std::vector<Eigen::Vector3f> pts = dropped;
  pts.insert(pts.end(), kept.begin(), kept.end());

  nbs::DynamicModel m(g);
  const auto st = m.integrateScan(poseAt(o, yaw), pts);
  EXPECT_EQ(st.points_operator, dropped.size());
  EXPECT_EQ(st.points_used, kept.size());
  for (const auto& p : kept) EXPECT_EQ(m.grid().at(g.voxelOf(p.cast<double>())), VoxelState::Occupied);
  for (const auto& p : dropped) EXPECT_NE(m.grid().at(g.voxelOf(p.cast<double>())), VoxelState::Occupied);

  // Disabled: everything is integrated.
  nbs::DynamicModel m2(g);
  nbs::IntegrateOptions off;
  off.operator_filter = false;
  const auto st2 = m2.integrateScan(poseAt(o, yaw), pts, off);
  EXPECT_EQ(st2.points_operator, 0u);
  EXPECT_EQ(st2.points_used, pts.size());
  for (const auto& p : pts) EXPECT_EQ(m2.grid().at(g.voxelOf(p.cast<double>())), VoxelState::Occupied);
}

TEST(DynamicModel, EraserClearsAnOccupiedVoxelInFrontOfANewEndpointOnTheTenthScan) {
  const auto g = geo(60, 20, 20);
  const Eigen::Vector3d o(0.55, 1.05, 1.05);
  const Eigen::Vector3f person(3.05f, 1.05f, 1.05f), wall(5.05f, 1.05f, 1.05f);
  const Eigen::Vector3i vp = g.voxelOf(person.cast<double>()), vw = g.voxelOf(wall.cast<double>());
  nbs::DynamicModel m(g);
  auto s1 = m.integrateScan(poseAt(o), {person});
  EXPECT_FALSE(s1.eraser_ran);
  ASSERT_EQ(m.grid().at(vp), VoxelState::Occupied);
  for (int scan = 2; scan <= 9; ++scan) {
    const auto s = m.integrateScan(poseAt(o), {wall});
    EXPECT_FALSE(s.eraser_ran);
    EXPECT_EQ(s.voxels_erased, 0u);
    EXPECT_EQ(m.grid().at(vp), VoxelState::Occupied) << "scan " << scan << ": an ordinary ray freed an occupied voxel";
    EXPECT_EQ(m.grid().at(vw), VoxelState::Occupied);
  }
  const auto s10 = m.integrateScan(poseAt(o), {wall});
  EXPECT_EQ(s10.scan_index, 10u);
  EXPECT_TRUE(s10.eraser_ran);
  EXPECT_EQ(s10.voxels_erased, 1u);
  EXPECT_EQ(m.grid().at(vp), VoxelState::Free);
  EXPECT_EQ(m.grid().at(vw), VoxelState::Occupied);
  EXPECT_EQ(m.scanCount(), 10u);
}

TEST(DynamicModel, EraserKeepsTheEndpointsOfItsOwnScan) {
  const auto g = geo(60, 20, 20);
  const Eigen::Vector3d o(0.55, 1.05, 1.05);
  const Eigen::Vector3f person(3.05f, 1.05f, 1.05f), wall(5.05f, 1.05f, 1.05f), box(2.05f, 1.05f, 1.05f);
  nbs::DynamicModel m(g);
  nbs::IntegrateOptions opt;
  opt.eraser_period = 2;
  m.integrateScan(poseAt(o), {box}, opt);
  // Scan 2 (an eraser scan) sees the person in front of the wall, in either order: the person
  // stays, the old box in front of both is erased.
  const auto s = m.integrateScan(poseAt(o), {wall, person}, opt);
  EXPECT_TRUE(s.eraser_ran);
  EXPECT_EQ(s.voxels_erased, 1u);
  EXPECT_EQ(m.grid().at(g.voxelOf(person.cast<double>())), VoxelState::Occupied);
  EXPECT_EQ(m.grid().at(g.voxelOf(wall.cast<double>())), VoxelState::Occupied);
  EXPECT_EQ(m.grid().at(g.voxelOf(box.cast<double>())), VoxelState::Free);
  EXPECT_EQ(m.grid().count(VoxelState::Occupied), 2u);
  // eraser_period 0: never.
  nbs::DynamicModel m2(g);
  opt.eraser_period = 0;
  m2.integrateScan(poseAt(o), {box}, opt);
  for (int i = 0; i < 12; ++i) EXPECT_FALSE(m2.integrateScan(poseAt(o), {wall}, opt).eraser_ran);
  EXPECT_EQ(m2.grid().at(g.voxelOf(box.cast<double>())), VoxelState::Occupied);
}

TEST(DynamicModel, DedupCastsOneRayPerEndpointVoxel) {
  const auto g = geo(40, 30, 20);
  const Eigen::Vector3d o = Eigen::Vector3f(0.537f, 0.512f, 0.493f).cast<double>();  // float-exact
  std::vector<Eigen::Vector3f> pts;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.01f, 0.09f);
  for (int i = 0; i < 100; ++i) pts.emplace_back(3.2f + u(rng), 1.7f + u(rng), 1.2f + u(rng));  // one voxel
  pts.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f);
  pts.emplace_back(static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z()));
  nbs::DynamicModel a(g), b(g);
  const auto sa = a.integrateScan(poseAt(o), pts);
  nbs::IntegrateOptions exact;
  exact.dedup_endpoints = false;
  const auto sb = b.integrateScan(poseAt(o), pts, exact);
  EXPECT_EQ(sa.points_used, 100u);
  EXPECT_EQ(sa.points_invalid, 1u);
  EXPECT_EQ(sa.points_min_range, 1u);
  EXPECT_EQ(sa.endpoint_voxels, 1u);
  EXPECT_EQ(sa.rays_cast, 1u);
  EXPECT_EQ(sb.rays_cast, 100u);
  EXPECT_EQ(sb.endpoint_voxels, 1u);
  EXPECT_EQ(a.grid().count(VoxelState::Occupied), 1u);
  EXPECT_EQ(b.grid().count(VoxelState::Occupied), 1u);
  // The exact mode frees a superset of the representative ray's voxels.
  const auto fa = voxelsIn(a.grid(), VoxelState::Free), fb = voxelsIn(b.grid(), VoxelState::Free);
  EXPECT_TRUE(std::includes(fb.begin(), fb.end(), fa.begin(), fa.end()));
}

TEST(DynamicModel, EndpointsOutsideTheGridCarveUpToTheBorder) {
  const auto g = geo(20, 20, 20);
  const Eigen::Vector3d o(0.537, 0.512, 0.493);
  const Eigen::Vector3f p(3.013f, 1.271f, 0.887f);  // beyond x = 2 m
  nbs::DynamicModel m(g);
  const auto st = m.integrateScan(poseAt(o), {p});
  EXPECT_EQ(st.points_outside_grid, 1u);
  EXPECT_EQ(m.grid().count(VoxelState::Occupied), 0u);
  EXPECT_EQ(voxelsIn(m.grid(), VoxelState::Free), exactSegmentVoxels(g, o, p.cast<double>(), true));
}

TEST(DynamicModel, SkippingSettledBlocksGivesTheSameModelAndStats) {
  // A room with a pillar scanned from 12 origins (every 3rd scan an eraser scan), with points
  // beyond max range, outside the grid and a moved object (the eraser's work): the skipping
  // walk gives the reference's grid and stats after every scan.
  StateGrid truth = room(6.3, 4.1, 2.9, {{{2.5, 1.5, 0.0}, {3.0, 2.0, 2.9}}});
  const auto& g = truth.geometry();
  const auto dirs = raycast::directionSet(raycast::ScannerModel::lidar(1.5, 2.0));
  nbs::IntegrateOptions skip, ref;
  skip.eraser_period = ref.eraser_period = 3;
  skip.max_range_m = ref.max_range_m = 4.0;
  ref.skip_settled_blocks = false;
  nbs::DynamicModel a(g), b(g);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> ux(0.4, 5.9), uy(0.4, 3.7), uz(0.3, 2.5);
  std::size_t erased = 0, truncated = 0, outside = 0;
  for (int s = 0; s < 12; ++s) {
    if (s == 6) truth = room(6.3, 4.1, 2.9, {{{3.5, 2.5, 0.0}, {4.0, 3.0, 2.9}}});  // the pillar moves
    const raycast::DenseRayCaster caster(truth);
    Eigen::Vector3d o(ux(rng), uy(rng), uz(rng));
    if (truth.at(g.voxelOf(o)) != VoxelState::Free) o = Eigen::Vector3d(0.73, 0.61, 1.02);
    std::vector<raycast::RayHit> hits;
    raycast::CastQuery q;
    q.max_range_m = 50;
    caster.castMany(o, dirs, q, hits);
    std::vector<Eigen::Vector3f> pts;
    std::uniform_real_distribution<double> jitter(-0.045, 0.045);  // not only voxel centres
    for (const auto& h : hits)
      if (h.kind == raycast::HitKind::Occupied)
        pts.push_back((g.center(h.voxel) + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng))).cast<float>());
    for (int k = 0; k < 50; ++k) pts.emplace_back(7.5f + 0.01f * k, 1.0f, 1.0f);  // outside the grid
    const auto sa = a.integrateScan(poseAt(o, 30.0 * s), pts, skip);
    const auto sb = b.integrateScan(poseAt(o, 30.0 * s), pts, ref);
    ASSERT_TRUE(a.grid().data() == b.grid().data()) << "scan " << s;
    EXPECT_EQ(sa.eraser_ran, sb.eraser_ran);
    EXPECT_EQ(sa.points_used, sb.points_used);
    EXPECT_EQ(sa.points_max_range, sb.points_max_range);
    EXPECT_EQ(sa.points_outside_grid, sb.points_outside_grid);
    EXPECT_EQ(sa.rays_cast, sb.rays_cast);
    EXPECT_EQ(sa.voxel_steps, sb.voxel_steps);
    EXPECT_EQ(sa.voxels_occupied, sb.voxels_occupied);
    EXPECT_EQ(sa.voxels_freed, sb.voxels_freed) << "scan " << s;
    EXPECT_EQ(sa.voxels_erased, sb.voxels_erased) << "scan " << s;
    erased += sb.voxels_erased;
    truncated += sb.points_max_range;
    outside += sb.points_outside_grid;
  }
  EXPECT_GT(erased, 0u);
  EXPECT_GT(truncated, 0u);
  EXPECT_GT(outside, 0u);
}

TEST(DynamicModel, LidarScanOfARoomRoundTripsThroughOctoMap) {
  const StateGrid truth = room(4.0, 3.0, 2.5, {{{1.5, 1.0, 0.0}, {2.0, 1.6, 2.5}}});
  const auto& g = truth.geometry();
  const raycast::DenseRayCaster caster(truth);
  const auto dirs = raycast::directionSet(raycast::ScannerModel::lidar(2.0, 3.0));
  nbs::DynamicModel m(g);
  std::size_t total_points = 0;
  for (const Eigen::Vector3d& o : {Eigen::Vector3d(0.73, 0.61, 1.02), Eigen::Vector3d(3.21, 2.43, 1.02)}) {
    std::vector<raycast::RayHit> hits;
    raycast::CastQuery q;
    q.max_range_m = 50;
    caster.castMany(o, dirs, q, hits);
    std::vector<Eigen::Vector3f> pts;
    for (const auto& h : hits)
      if (h.kind == raycast::HitKind::Occupied) pts.push_back(g.center(h.voxel).cast<float>());
    total_points += pts.size();
    m.integrateScan(poseAt(o, 45.0), pts);
  }
  ASSERT_GT(total_points, 1000u);
  // Observed occupied voxels are true surface voxels (endpoints are hit voxel centres).
  for (const std::size_t i : voxelsIn(m.grid(), VoxelState::Occupied)) EXPECT_EQ(truth.data()[i], 1);
  EXPECT_GT(m.grid().count(VoxelState::Free), 1000u);
  EXPECT_GT(m.grid().count(VoxelState::Unknown), 0u);
  const auto tree = m.exportOctree();
  ASSERT_TRUE(tree);
  const StateGrid back = StateGrid::fromOctree(*tree, g);
  EXPECT_TRUE(back.data() == m.grid().data());
}

// ---------------------------------------------------------------------------------------------
// Approximated static model update (Sec. 3.4.3)

namespace {

// A room with a pillar and a solid block (interior voxels occupied too, for the enclosed early out).
StateGrid roomWithPillar() {
  StateGrid truth = room(6.0, 4.0, 3.0, {{{2.5, 1.5, 0.0}, {3.0, 2.0, 3.0}}});
  const auto& g = truth.geometry();
  for (int k = 2; k < 9; ++k)
    for (int j = 8; j < 15; ++j)
      for (int i = 40; i < 47; ++i) truth.set(g.voxelOf(Eigen::Vector3d(0.05, 0.05, 0.05) + 0.1 * Eigen::Vector3d(i, j, k)),
                                             VoxelState::Occupied);
  return truth;
}

}  // namespace

TEST(StaticEstimate, EqualsTheTrueVisibleSetWhenTheDynamicModelIsComplete) {
  const StateGrid truth = roomWithPillar();
  const auto& g = truth.geometry();
  const StateGrid dynamic = copyOf(truth);
  StateGrid stat(g, VoxelState::Unknown);
  const Eigen::Vector3d o(1.03, 1.74, 1.01);
  const double min_r = 0.6, max_r = 20.0;
  const auto st = nbs::estimateStaticScan(dynamic, stat, o, min_r, max_r);

  const raycast::DenseRayCaster caster(truth);
  const pk::OccupiedIndex index(truth, -1e9, 1e9);
  const pk::BitSet seen = pk::visibility3DReverse(caster, index, o, min_r, max_r);
  ASSERT_GT(seen.count(), 1000u);
  EXPECT_EQ(st.voxels_visible, seen.count());
  EXPECT_EQ(st.voxels_occupied, seen.count());
  EXPECT_GT(st.voxels_enclosed, 0u);
  EXPECT_EQ(stat.count(VoxelState::Occupied), seen.count());
  for (std::size_t id = 0; id < index.size(); ++id)
    ASSERT_EQ(stat.at(index.voxel(id)) == VoxelState::Occupied, seen.test(id)) << "voxel id " << id;

  // Free voxels: exactly the voxels along the successful rays (recomputed here: the first of the 9
  // samples whose cast hits the voxel), never a truth-occupied voxel.
  std::set<std::size_t> expected_free;
  const double a = 0.499 * g.resolution;
  for (const std::size_t id : seen.members()) {
    const Eigen::Vector3i v = index.voxel(id);
    const Eigen::Vector3d c = g.center(v);
    for (int s = 0; s < 9; ++s) {
      const Eigen::Vector3d p =
          s == 0 ? c : Eigen::Vector3d(c + Eigen::Vector3d((s - 1) & 1 ? a : -a, (s - 1) & 2 ? a : -a, (s - 1) & 4 ? a : -a));
      raycast::CastQuery q;
      q.max_range_m = (p - o).norm() + g.resolution;
      const auto h = caster.cast(o, (p - o).normalized(), q);
      if (h.kind == raycast::HitKind::Occupied && h.voxel == v) {
        nbs::forEachVoxelOnSegment(g, o, p, false, [&](std::size_t i) {
          if (truth.data()[i] != 1) expected_free.insert(i);
        });
        break;
      }
    }
  }
  const auto got_free = voxelsIn(stat, VoxelState::Free);
  EXPECT_EQ(got_free, expected_free);
  EXPECT_EQ(st.voxels_freed, got_free.size());
  for (const std::size_t i : got_free) ASSERT_EQ(truth.data()[i], 0);

  // The pillar's shadow (behind it on the line y = 1.74, z = 1.01) stays unknown, the space in front
  // of it is free.
  for (double x = 3.15; x < 5.9; x += 0.1)
    EXPECT_EQ(stat.at(g.voxelOf(Eigen::Vector3d(x, 1.74, 1.01))), VoxelState::Unknown) << "x " << x;
  EXPECT_EQ(stat.at(g.voxelOf(Eigen::Vector3d(6.01, 1.74, 1.01))), VoxelState::Unknown);  // the far wall
  for (double x = 1.65; x < 2.4; x += 0.1)
    EXPECT_EQ(stat.at(g.voxelOf(Eigen::Vector3d(x, 1.74, 1.01))), VoxelState::Free) << "x " << x;

  // Nothing nearer than the minimum range is occupied.
  for (const std::size_t id : seen.members()) EXPECT_GE((g.center(index.voxel(id)) - o).norm(), min_r);
}

namespace {
// A cluttered partial dynamic model: boxes of occupied voxels, a few unknown slabs (parts the
// LiDAR has not seen), the floor and a far wall.
StateGrid clutteredModel(const world::GridGeometry& g) {
  StateGrid dyn(g, VoxelState::Free);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Boxes of occupied voxels, and a few unknown slabs (parts the LiDAR has not seen).
  for (int b = 0; b < 260; ++b) {
    const Eigen::Vector3i lo(static_cast<int>(u(rng) * 215), static_cast<int>(u(rng) * 125), static_cast<int>(u(rng) * 36));
    const Eigen::Vector3i sz(1 + static_cast<int>(u(rng) * 5), 1 + static_cast<int>(u(rng) * 5), 1 + static_cast<int>(u(rng) * 4));
    const auto state = b % 9 == 0 ? VoxelState::Unknown : VoxelState::Occupied;
    for (int k = lo.z(); k < std::min(40, lo.z() + sz.z()); ++k)
      for (int j = lo.y(); j < std::min(130, lo.y() + sz.y()); ++j)
        for (int i = lo.x(); i < std::min(220, lo.x() + sz.x()); ++i) dyn.set({i, j, k}, state);
  }
  for (int j = 0; j < 130; ++j)  // floor, and a wall at the far end
    for (int i = 0; i < 220; ++i) dyn.set({i, j, 0}, VoxelState::Occupied);
  for (int k = 0; k < 40; ++k)
    for (int j = 0; j < 130; ++j) dyn.set({219, j, k}, VoxelState::Occupied);
  return dyn;
}
}  // namespace

// The batched casts (castMany with one max range for the batch) against the casts one at a time,
// each with its own max range: the same static grid and the same stats, on a cluttered partial
// model with unknown space (more candidates than one batch chunk holds), for both carve options,
// origins inside and outside the grid and a range that cuts through the clutter.
TEST(StaticEstimate, BatchedCastsGiveTheOneAtATimeResult) {
  const auto g = geo(220, 130, 40, 0.1, Eigen::Vector3d(-1.0, -0.5, 0.0));
  const StateGrid dyn = clutteredModel(g);
  const std::vector<Eigen::Vector3d> origins = {{3.03, 4.47, 1.01}, {15.52, 9.91, 2.33}, {-3.0, 6.0, 1.5}};
  std::size_t candidates = 0;
  for (const bool carve_unknown : {true, false})
    for (const auto& o : origins)
      for (const double max_r : {8.0, 40.0}) {
        nbs::StaticEstimateOptions opt;
        opt.carve_unknown = carve_unknown;
        StateGrid a(g, VoxelState::Unknown), b(g, VoxelState::Unknown);
        const auto sa = nbs::estimateStaticScan(dyn, a, o, 0.6, max_r, opt);
        const auto sb = nbs::detail::estimateStaticScanOneRayAtATime(dyn, b, o, 0.6, max_r, opt);
        SCOPED_TRACE("origin " + std::to_string(o.x()) + ", max range " + std::to_string(max_r));
        EXPECT_TRUE(a.data() == b.data());
        EXPECT_EQ(sa.voxels_tested, sb.voxels_tested);
        EXPECT_EQ(sa.voxels_enclosed, sb.voxels_enclosed);
        EXPECT_EQ(sa.casts, sb.casts);
        EXPECT_EQ(sa.voxels_visible, sb.voxels_visible);
        EXPECT_EQ(sa.voxels_occupied, sb.voxels_occupied);
        EXPECT_EQ(sa.voxels_freed, sb.voxels_freed);
        EXPECT_GT(sa.voxels_visible, 1000u);
        EXPECT_GT(sa.casts, sa.voxels_tested - sa.voxels_enclosed);  // corner samples were cast too
        candidates = std::max(candidates, sa.voxels_tested - sa.voxels_enclosed);
      }
  EXPECT_GT(candidates, 32768u);  // more than one batch chunk
}

// The fast exact visibility test (pk::ExactVisibility) against the batched casts and the casts one
// at a time: the same static grid and stats on the cluttered partial model (unknown slabs pass
// rays), for both carve options and a fresh and a known static model, from origins in general
// position, on a voxel corner, face and edge (traversal ties), inside an occupied box and outside
// the grid (the last two are not its case: there the casts answer). estimateStaticScans shares
// one ExactVisibility over its origins and gives the single estimates' result.
TEST(StaticEstimate, ExactVisibilityGivesTheCastsResult) {
  const auto g = geo(220, 130, 40, 0.1, Eigen::Vector3d(-1.0, -0.5, 0.0));
  const StateGrid dyn = clutteredModel(g);
  // An occupied voxel above the floor (a box's), for an origin inside it.
  Eigen::Vector3d in_box = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < dyn.data().size() && in_box.isZero(); ++i) {
    const Eigen::Vector3i v(static_cast<int>(i % 220), static_cast<int>(i / 220 % 130), static_cast<int>(i / (220 * 130)));
    if (v.z() > 2 && v.x() > 5 && v.x() < 210 && v.y() > 5 && v.y() < 120 && dyn.at(v) == VoxelState::Occupied) in_box = g.center(v);
  }
  ASSERT_FALSE(in_box.isZero());
  const std::vector<Eigen::Vector3d> origins = {{3.03, 4.47, 1.01}, {15.52, 9.91, 2.33}, {3.0, 4.5, 1.0},
                                                {3.05, 4.5, 1.0},   {3.05, 4.55, 1.0},   in_box,
                                                {-3.0, 6.0, 1.5}};
  std::size_t exact_used = 0;
  for (const bool known : {false, true})
    for (const bool carve_unknown : {true, false})
      for (const auto& o : origins) {
        SCOPED_TRACE(std::string(known ? "known" : "fresh") + (carve_unknown ? ", carving unknown" : "") + ", origin " +
                     std::to_string(o.x()) + " " + std::to_string(o.y()) + " " + std::to_string(o.z()));
        nbs::StaticEstimateOptions exact, cast;
        exact.carve_unknown = cast.carve_unknown = carve_unknown;
        cast.exact_visibility = false;
        StateGrid a(g, VoxelState::Unknown), b(g, VoxelState::Unknown), c(g, VoxelState::Unknown);
        if (known)  // a static model with some knowledge: what one estimate from elsewhere wrote
          for (StateGrid* m : {&a, &b, &c}) nbs::estimateStaticScan(dyn, *m, {10.02, 6.01, 1.49}, 0.6, 40.0, cast);
        const auto sa = nbs::estimateStaticScan(dyn, a, o, 0.6, 40.0, exact);
        const auto sb = nbs::estimateStaticScan(dyn, b, o, 0.6, 40.0, cast);
        const auto sc = nbs::detail::estimateStaticScanOneRayAtATime(dyn, c, o, 0.6, 40.0, exact);
        const bool handles = pk::ExactVisibility::handles(dyn, o);
        EXPECT_EQ(handles, o != in_box && o.x() > 0.0);
        EXPECT_EQ(sa.exact_scans, handles ? 1u : 0u);
        EXPECT_EQ(sb.exact_scans, 0u);
        EXPECT_EQ(sc.exact_scans, 0u);
        exact_used += sa.exact_scans;
        EXPECT_TRUE(a.data() == b.data());
        EXPECT_TRUE(a.data() == c.data());
        for (const auto* s2 : {&sb, &sc}) {
          EXPECT_EQ(sa.voxels_tested, s2->voxels_tested);
          EXPECT_EQ(sa.voxels_enclosed, s2->voxels_enclosed);
          EXPECT_EQ(sa.casts, s2->casts);
          EXPECT_EQ(sa.voxels_visible, s2->voxels_visible);
          EXPECT_EQ(sa.voxels_occupied, s2->voxels_occupied);
          EXPECT_EQ(sa.voxels_freed, s2->voxels_freed);
        }
        if (o != in_box) {
          EXPECT_GT(sa.voxels_visible, 1000u);
        }
      }
  EXPECT_EQ(exact_used, 4u * 5u);
  // Several origins at once (one ExactVisibility for all) and one after the other.
  StateGrid all(g, VoxelState::Unknown), each(g, VoxelState::Unknown);
  const auto st_all = nbs::estimateStaticScans(dyn, all, origins, 0.6, 40.0);
  std::size_t visible = 0, freed = 0, casts = 0;
  for (const auto& o : origins) {
    const auto s1 = nbs::estimateStaticScan(dyn, each, o, 0.6, 40.0);
    visible += s1.voxels_visible, freed += s1.voxels_freed, casts += s1.casts;
  }
  EXPECT_TRUE(all.data() == each.data());
  EXPECT_EQ(st_all.exact_scans, 5u);
  EXPECT_EQ(st_all.voxels_visible, visible);
  EXPECT_EQ(st_all.voxels_freed, freed);
  EXPECT_EQ(st_all.casts, casts);
}

// The walks that skip the settled blocks against the plain walks and the one-at-a-time reference:
// the same static grid and stats on a static model already mostly known (Free, with unknown boxes
// left, every voxel the dynamic model does not know Unknown, some Occupied), for both carve
// options (carve_unknown false leaves the dynamic Unknown voxels: their blocks are not marked),
// where the skipping is used; on a fresh static model, where most blocks are unsettled, it is not.
TEST(StaticEstimate, SkippingSettledBlocksGivesThePlainWalksResult) {
  const auto g = geo(220, 130, 40, 0.1, Eigen::Vector3d(-1.0, -0.5, 0.0));
  const StateGrid dyn = clutteredModel(g);
  StateGrid known(g, VoxelState::Free);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int b = 0; b < 40; ++b) {
    const Eigen::Vector3i lo(static_cast<int>(u(rng) * 210), static_cast<int>(u(rng) * 120), static_cast<int>(u(rng) * 32));
    const Eigen::Vector3i sz(2 + static_cast<int>(u(rng) * 10), 2 + static_cast<int>(u(rng) * 10), 2 + static_cast<int>(u(rng) * 8));
    for (int k = lo.z(); k < std::min(40, lo.z() + sz.z()); ++k)
      for (int j = lo.y(); j < std::min(130, lo.y() + sz.y()); ++j)
        for (int i = lo.x(); i < std::min(220, lo.x() + sz.x()); ++i) known.set({i, j, k}, VoxelState::Unknown);
  }
  for (std::size_t i = 0; i < dyn.data().size(); ++i) {
    if (dyn.data()[i] == static_cast<std::uint8_t>(VoxelState::Unknown))
      known.data()[i] = static_cast<std::uint8_t>(VoxelState::Unknown);
    if (dyn.data()[i] == static_cast<std::uint8_t>(VoxelState::Occupied) && u(rng) < 0.5)
      known.data()[i] = static_cast<std::uint8_t>(VoxelState::Occupied);
  }
  const std::vector<Eigen::Vector3d> origins = {{3.03, 4.47, 1.01}, {15.52, 9.91, 2.33}, {-3.0, 6.0, 1.5}};
  for (const bool fresh : {false, true})
    for (const bool carve_unknown : {true, false})
      for (const auto& o : origins) {
        SCOPED_TRACE(std::string(fresh ? "fresh" : "known") + (carve_unknown ? ", carving unknown" : "") + ", origin " +
                     std::to_string(o.x()));
        nbs::StaticEstimateOptions skip, plain;
        skip.carve_unknown = plain.carve_unknown = carve_unknown;
        plain.skip_settled_blocks = false;
        StateGrid a(g, VoxelState::Unknown), b(g, VoxelState::Unknown), c(g, VoxelState::Unknown);
        if (!fresh)
          for (StateGrid* m : {&a, &b, &c}) m->data() = known.data();
        const auto sa = nbs::estimateStaticScan(dyn, a, o, 0.6, 40.0, skip);
        const auto sb = nbs::estimateStaticScan(dyn, b, o, 0.6, 40.0, plain);
        const auto sc = nbs::detail::estimateStaticScanOneRayAtATime(dyn, c, o, 0.6, 40.0, skip);
        EXPECT_EQ(sa.skipping_scans, fresh ? 0u : 1u);
        EXPECT_EQ(sb.skipping_scans, 0u);
        EXPECT_EQ(sc.skipping_scans, 0u);
        EXPECT_TRUE(a.data() == b.data());
        EXPECT_TRUE(a.data() == c.data());
        for (const auto* s2 : {&sb, &sc}) {
          EXPECT_EQ(sa.casts, s2->casts);
          EXPECT_EQ(sa.voxels_visible, s2->voxels_visible);
          EXPECT_EQ(sa.voxels_occupied, s2->voxels_occupied);
          EXPECT_EQ(sa.voxels_freed, s2->voxels_freed);
        }
        EXPECT_GT(sa.voxels_freed, fresh ? 100000u : 1000u);  // the walks did change the model
      }
}

TEST(StaticEstimate, SeveralOriginsCommuteAndOnlyAddToTheModel) {
  const StateGrid truth = roomWithPillar();
  const auto& g = truth.geometry();
  const std::vector<Eigen::Vector3d> origins = {{1.03, 1.74, 1.01}, {4.51, 2.93, 1.21}, {5.02, 0.61, 0.83}};
  StateGrid s1(g, VoxelState::Unknown), s2(g, VoxelState::Unknown);
  const auto a = nbs::estimateStaticScans(truth, s1, origins, 0.6, 20.0);
  nbs::estimateStaticScans(truth, s2, {origins[2], origins[0], origins[1]}, 0.6, 20.0);
  EXPECT_EQ(a.scans, 3u);
  EXPECT_TRUE(s1.data() == s2.data());
  // The union of the single estimates.
  StateGrid single(g, VoxelState::Unknown);
  std::size_t visible_sum = 0;
  for (const auto& o : origins) {
    StateGrid one(g, VoxelState::Unknown);
    visible_sum += nbs::estimateStaticScan(truth, one, o, 0.6, 20.0).voxels_visible;
    for (std::size_t i = 0; i < one.data().size(); ++i)
      if (one.data()[i] != 2 && single.data()[i] != 1) single.data()[i] = one.data()[i];
  }
  EXPECT_EQ(a.voxels_visible, visible_sum);
  EXPECT_TRUE(single.data() == s1.data());
  // The static estimate is consistent with the truth.
  const auto c = nbs::compareModels(truth, s1);
  EXPECT_EQ(c.M_f, 0u);
  EXPECT_EQ(c.M_o, 0u);
  EXPECT_GT(nbs::similaritySM(c), 0.5);
  // Different geometries throw.
  StateGrid other(geo(3, 3, 3), VoxelState::Unknown);
  EXPECT_THROW(nbs::estimateStaticScan(truth, other, origins[0], 0.6, 20.0), std::invalid_argument);
}

TEST(StaticEstimate, UnknownSpaceDoesNotBlockAndMaxRangeLimits) {
  // A wall at x = 3 m, the space before it unknown in the dynamic model: still visible.
  const auto g = geo(40, 20, 20);
  StateGrid dyn(g, VoxelState::Unknown);
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 20; ++j) dyn.set({30, j, k}, VoxelState::Occupied);
  const Eigen::Vector3d o(0.55, 1.05, 1.05);
  StateGrid stat(g, VoxelState::Unknown);
  const auto st = nbs::estimateStaticScan(dyn, stat, o, 0.0, 2.7);  // only wall voxels within 2.7 m
  EXPECT_GT(st.voxels_visible, 0u);
  EXPECT_EQ(stat.at({30, 10, 10}), VoxelState::Occupied);
  EXPECT_EQ(stat.at({20, 10, 10}), VoxelState::Free);
  for (const std::size_t i : voxelsIn(stat, VoxelState::Occupied)) {
    const Eigen::Vector3i v(static_cast<int>(i % 40), static_cast<int>((i / 40) % 20), static_cast<int>(i / 800));
    EXPECT_LE((g.center(v) - o).norm(), 2.7);
  }
  EXPECT_EQ(stat.at({30, 0, 0}), VoxelState::Unknown);  // 2.9 m away
  // carve_unknown = false: the same visible set, but only dynamic-free voxels become free.
  dyn.set({20, 10, 10}, VoxelState::Free);
  StateGrid known(g, VoxelState::Unknown);
  nbs::StaticEstimateOptions opt;
  opt.carve_unknown = false;
  const auto st2 = nbs::estimateStaticScan(dyn, known, o, 0.0, 2.7, opt);
  EXPECT_EQ(st2.voxels_visible, st.voxels_visible);
  EXPECT_EQ(known.count(VoxelState::Occupied), stat.count(VoxelState::Occupied));
  EXPECT_EQ(known.at({20, 10, 10}), VoxelState::Free);
  EXPECT_EQ(known.count(VoxelState::Free), 1u);
}
