#include "ess/pk/pk_phase.hpp"
#include "ess/world/primitives.hpp"
#include "ess/world/voxel_grid.hpp"

#include "rooms.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace ess;
using namespace ess::pk;

namespace {

using ess::test::room;

world::Grid2D grid2(int w, int h) {
  world::Grid2D g;
  g.width = w;
  g.height = h;
  g.resolution = 0.1;
  g.cells.assign(static_cast<std::size_t>(w) * h, 0);
  return g;
}

PkConfig smallConfig() {
  PkConfig c;
  c.robot_radius_m = 0.2;
  c.inflation_margin_m = 0.0;
  c.candidate_step_m = 0.5;
  c.candidate_offset_m = 0.2;
  c.start_xy = {0.75, 0.75};
  c.scanner = raycast::ScannerModel::terrestrial(0.1, 1.0);
  c.scanner.min_range_m = 0.3;
  c.scanner.max_range_m = 20;
  c.max_sps = 4;
  return c;
}

}  // namespace

TEST(BitSet, CountsUnionsAndSubsets) {
  BitSet a(130), b(130);
  for (int i : {0, 5, 64, 129}) a.set(i);
  for (int i : {5, 64, 100}) b.set(i);
  EXPECT_EQ(a.count(), 4u);
  EXPECT_EQ(a.countNotIn(b), 2u);
  EXPECT_FALSE(a.isSubsetOf(b));
  BitSet u = a;
  u.unite(b);
  EXPECT_EQ(u.count(), 5u);
  EXPECT_TRUE(a.isSubsetOf(u));
  EXPECT_EQ(u.members(), (std::vector<std::size_t>{0, 5, 64, 100, 129}));
}

TEST(Grid2D, InflationIsADiskDilation) {
  auto g = grid2(21, 21);
  g.at(10, 10) = 1;
  const auto f = inflate(g, 0.3);  // 3 cells
  std::size_t n = 0;
  for (int j = 0; j < 21; ++j)
    for (int i = 0; i < 21; ++i) {
      const bool in = (i - 10) * (i - 10) + (j - 10) * (j - 10) <= 9;
      EXPECT_EQ(f.at(i, j) != 0, in) << i << "," << j;
      n += f.at(i, j);
    }
  EXPECT_EQ(n, 29u);
}

TEST(Grid2D, EnclosedAreaIsNeverReachable) {
  auto g = grid2(30, 30);
  for (int k = 10; k <= 20; ++k) g.at(k, 10) = g.at(k, 20) = g.at(10, k) = g.at(20, k) = 1;  // closed square
  const auto reach = reachableFrom(g, {2, 2});
  for (int j = 11; j < 20; ++j)
    for (int i = 11; i < 20; ++i) EXPECT_EQ(reach[j * 30 + i], 0);
  EXPECT_EQ(reach[2 * 30 + 25], 1);
  // A diagonal gap of one corner does not let the robot cut through.
  auto d = grid2(5, 5);
  d.at(1, 0) = d.at(0, 1) = 1;
  EXPECT_EQ(reachableFrom(d, {0, 0})[1 * 5 + 1], 0);
}

TEST(Grid2D, DijkstraCostsOneAndSqrtTwo) {
  const auto g = grid2(10, 10);
  const auto sp = dijkstra(g, {0, 0});
  EXPECT_DOUBLE_EQ(sp.dist[0 * 10 + 5], 5.0);
  EXPECT_NEAR(sp.dist[3 * 10 + 3], 3 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(sp.dist[2 * 10 + 7], 5 + 2 * std::sqrt(2.0), 1e-12);
  const auto path = extractPath(g, sp, {7, 2});
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(path.front(), Eigen::Vector2i(0, 0));
  EXPECT_EQ(path.back(), Eigen::Vector2i(7, 2));
}

TEST(Visibility2D, CircleMethodsAndRayTables) {
  for (auto m : {CircleMethod::Bresenham, CircleMethod::AngleIncrement}) {
    const auto pts = circlePoints(m, 50, 0.1);
    ASSERT_GT(pts.size(), 100u);
    for (const auto& p : pts) EXPECT_NEAR(p.cast<double>().norm(), 50.0, 1.5);
  }
  // Eq. 3.1-3.2 at 90 deg steps: floor(R cos t), floor(R sin t), t = -180, -90, 0, 90.
  const auto four = circlePoints(CircleMethod::AngleIncrement, 10, 90.0);
  ASSERT_EQ(four.size(), 4u);
  EXPECT_EQ(four[0], Eigen::Vector2i(-10, -1));  // sin(-180 deg) is a tiny negative number
  EXPECT_EQ(four[2], Eigen::Vector2i(10, 0));
  const auto line = bresenhamLine({5, 2});
  ASSERT_EQ(line.size(), 5u);
  EXPECT_EQ(line.back(), Eigen::Vector2i(5, 2));
}

TEST(Visibility2D, CorridorExactSet) {
  // A 1-cell corridor (y = 5) closed by walls: seen = x 1..7 on the row, i.e. up to the wall at 7.
  auto g = grid2(20, 11);
  for (int i = 0; i < 20; ++i) g.at(i, 4) = g.at(i, 6) = 1;
  g.at(7, 5) = 1;
  const auto table = buildRayTable(CircleMethod::Bresenham, 30);
  const auto seen = visibility2D(g, table, {0, 5}, 0.0);
  for (int i = 1; i < 20; ++i) EXPECT_EQ(seen.test(5 * 20 + i), i <= 7) << i;
  EXPECT_FALSE(seen.test(5 * 20 + 0));  // the scanner's own cell is not counted
}

TEST(Visibility2D, PillarCastsAShadowAndMinRangeHides) {
  auto g = grid2(41, 41);
  for (int k = 0; k < 41; ++k) g.at(k, 0) = g.at(k, 40) = g.at(0, k) = g.at(40, k) = 1;
  for (int j = 19; j <= 21; ++j)
    for (int i = 25; i <= 27; ++i) g.at(i, j) = 1;  // pillar east of the centre
  const auto table = buildRayTable(CircleMethod::AngleIncrement, 60, 0.1);
  const auto seen = visibility2D(g, table, {20, 20}, 0.0);
  EXPECT_TRUE(seen.test(20 * 41 + 25));   // the pillar's face
  EXPECT_FALSE(seen.test(20 * 41 + 27));  // its far side
  EXPECT_FALSE(seen.test(20 * 41 + 35));  // shadow on the axis
  EXPECT_FALSE(seen.test(20 * 41 + 40));  // the wall in the shadow
  EXPECT_TRUE(seen.test(35 * 41 + 40));   // the east wall far from the shadow
  EXPECT_TRUE(seen.test(20 * 41 + 0));    // the west wall
  // A scanner 3 cells from the west wall with a 5-cell minimum range sees no west wall at all.
  const auto near = visibility2D(g, table, {3, 20}, 5.0);
  for (int j = 18; j <= 22; ++j) EXPECT_FALSE(near.test(j * 41 + 0)) << j;
  for (int i = 1; i < 8; ++i) EXPECT_FALSE(near.test(20 * 41 + i)) << i;  // within 5 cells
  EXPECT_TRUE(near.test(20 * 41 + 10));
}

TEST(Visibility3D, ReverseSeesEveryInnerSurfaceVoxelOfAnEmptyRoom) {
  const auto g = room(2.0, 1.5, 1.2, {});
  const OccupiedIndex idx(g, -1e9, 1e9);
  const raycast::DenseRayCaster caster(g);
  const auto seen = visibility3DReverse(caster, idx, {1.05, 0.75, 0.6}, 0.0, 20.0);
  // Exactly the shell voxels with a face on the free inside are seen: the voxels along the room's
  // inner edges are covered on both faces by their neighbours and hidden.
  const auto& geo = g.geometry();
  std::size_t expected = 0;
  for (std::size_t id = 0; id < idx.size(); ++id) {
    const Eigen::Vector3i v = idx.voxel(id);
    bool free_face = false;
    for (int k = 0; k < 6; ++k) {
      Eigen::Vector3i n = v;
      n[k / 2] += (k % 2) ? 1 : -1;
      free_face |= geo.contains(n) && g.at(n) == raycast::VoxelState::Free;
    }
    expected += free_face;
    EXPECT_EQ(seen.test(id), free_face) << v.transpose();
  }
  EXPECT_GT(expected, idx.size() * 8 / 10);
  EXPECT_EQ(seen.count(), expected);
}

TEST(Visibility3D, PillarShadowAndReverseIsASupersetOfForward) {
  const auto g = room(4.0, 3.0, 2.0, {{{2.6, 1.3, 0.0}, {3.0, 1.7, 2.0}}});  // pillar east of the SP
  const OccupiedIndex idx(g, -1e9, 1e9);
  const raycast::DenseRayCaster caster(g);
  const Eigen::Vector3d sp(1.05, 1.55, 1.05);
  const auto fwd = visibility3DForward(caster, idx, sp, raycast::unitSphere(1.0), 0.0, 20.0);
  const auto rev = visibility3DReverse(caster, idx, sp, 0.0, 20.0);
  EXPECT_TRUE(fwd.isSubsetOf(rev)) << fwd.countNotIn(rev) << " forward voxels missing in reverse";
  EXPECT_GT(rev.count(), fwd.count());
  const auto& geo = g.geometry();
  auto id = [&](double x, double y, double z) {
    const Eigen::Vector3i v = geo.voxelOf({x, y, z});
    EXPECT_TRUE(geo.contains(v)) << x << " " << y << " " << z;
    const auto i = geo.contains(v) ? idx.idOf(geo.index(v)) : -1;
    EXPECT_GE(i, 0) << "not an occupied voxel: " << x << " " << y << " " << z;
    return static_cast<std::size_t>(std::max(i, 0));
  };
  EXPECT_TRUE(rev.test(id(2.65, 1.55, 1.05)));   // the pillar's west face
  EXPECT_FALSE(rev.test(id(4.05, 1.55, 1.05)));  // the east wall straight behind it
  EXPECT_TRUE(rev.test(id(4.05, 0.25, 1.05)));   // the east wall outside the shadow
  EXPECT_TRUE(rev.test(id(0.05, 1.55, 1.05)));   // the west wall
}

TEST(Visibility3D, MinimumRangeHidesNearWalls) {
  const auto g = room(3.0, 3.0, 2.0, {});
  const OccupiedIndex idx(g, -1e9, 1e9);
  const raycast::DenseRayCaster caster(g);
  const Eigen::Vector3d sp(0.35, 1.55, 1.05);  // 0.3 m from the west wall
  const auto& geo = g.geometry();
  const auto wall = idx.idOf(geo.index(geo.voxelOf({0.05, 1.55, 1.05})));
  for (bool reverse : {false, true}) {
    const auto none = reverse ? visibility3DReverse(caster, idx, sp, 0.0, 20.0)
                              : visibility3DForward(caster, idx, sp, raycast::unitSphere(1.0), 0.0, 20.0);
    const auto hidden = reverse ? visibility3DReverse(caster, idx, sp, 0.6, 20.0)
                                : visibility3DForward(caster, idx, sp, raycast::unitSphere(1.0), 0.6, 20.0);
    EXPECT_TRUE(none.test(wall)) << reverse;
    EXPECT_FALSE(hidden.test(wall)) << reverse;
    for (auto m : hidden.members())
      EXPECT_GE((geo.center(idx.voxel(m)) - sp).norm(), 0.6 - 1e-9) << reverse;
  }
}

TEST(Selection, GreedyFindsTheOptimumAndStopsAtTheThreshold) {
  // Universe of 12: A = {0..5}, B = {6..9}, C = {10, 11}, D = {0..2} (dominated), E = {5, 6}.
  std::vector<BitSet> s(5, BitSet(12));
  for (int i = 0; i <= 5; ++i) s[0].set(i);
  for (int i = 6; i <= 9; ++i) s[1].set(i);
  for (int i : {10, 11}) s[2].set(i);
  for (int i = 0; i <= 2; ++i) s[3].set(i);
  for (int i : {5, 6}) s[4].set(i);
  const auto all = selectGreedy(s, -1, 10, 1);
  ASSERT_EQ(all.size(), 3u);  // A, B, C cover everything; D and E add nothing
  EXPECT_EQ(all[0], (std::pair<int, std::size_t>{0, 6}));
  EXPECT_EQ(all[1], (std::pair<int, std::size_t>{1, 4}));
  EXPECT_EQ(all[2], (std::pair<int, std::size_t>{2, 2}));
  const auto thresh = selectGreedy(s, -1, 10, 3);
  EXPECT_EQ(thresh.size(), 2u);  // C's 2 new elements are below 3
  const auto fixed = selectGreedy(s, 3, 2, 1);
  EXPECT_EQ(fixed[0].first, 3);
  EXPECT_EQ(fixed[1].first, 1);  // B adds 4, A only 3 after D
}

TEST(Ordering, GreedyEqualsBruteForceOnALineAndTwoOptNeverLonger) {
  // Points on a line with the start at one end: greedy is optimal.
  const std::vector<double> x = {0, 1.5, 2.0, 4.5, 5.0, 7.25, 8.0, 11.0};
  DistanceMatrix d(x.size(), std::vector<double>(x.size()));
  for (std::size_t a = 0; a < x.size(); ++a)
    for (std::size_t b = 0; b < x.size(); ++b) d[a][b] = std::fabs(x[a] - x[b]);
  const auto g = greedyPath(d, 0);
  EXPECT_EQ(g, bruteForcePath(d, 0));
  EXPECT_DOUBLE_EQ(pathLength(d, g), 11.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 10);
  int improved = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 3 + trial % 6;  // 3..8
    std::vector<Eigen::Vector2d> p(n);
    for (auto& q : p) q = {u(rng), u(rng)};
    DistanceMatrix m(n, std::vector<double>(n));
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) m[a][b] = (p[a] - p[b]).norm();
    const auto gr = greedyPath(m, 0);
    const auto op = twoOpt(m, gr);
    const auto bf = bruteForcePath(m, 0);
    EXPECT_LE(pathLength(m, op), pathLength(m, gr) + 1e-9);
    EXPECT_GE(pathLength(m, op), pathLength(m, bf) - 1e-9);
    EXPECT_EQ(op.front(), 0);
    improved += pathLength(m, op) < pathLength(m, gr) - 1e-9;
  }
  EXPECT_GT(improved, 10);  // 2-opt does something
}

TEST(PkPhase, RoomWithPillarsEndToEnd) {
  const auto g = room(6.0, 4.0, 2.5, {{{2.0, 1.0, 0.0}, {2.4, 1.4, 2.5}}, {{4.0, 2.4, 0.0}, {4.4, 2.8, 2.5}}});
  for (auto mode : {VisibilityMode::TwoD, VisibilityMode::ThreeDForward, VisibilityMode::ThreeDExact}) {
    auto cfg = smallConfig();
    cfg.visibility = mode;
    const auto r = runPkPhase(g, cfg);
    ASSERT_EQ(r.status, PkStatus::Ok) << r.message;
    ASSERT_GE(r.sps.size(), 2u);
    EXPECT_LE(r.sps.size(), 4u);
    EXPECT_TRUE(r.sps[0].candidate == 0) << "the path starts at the start SP";
    EXPECT_GT(r.predicted_coverage, 0.5);
    EXPECT_LE(r.predicted_coverage, 1.0);
    EXPECT_LE(r.path_length_2opt_m, r.path_length_greedy_m + 1e-9);
    for (std::size_t k = 1; k < r.sps.size(); ++k)
      EXPECT_GE(r.sps[k].cumulative_coverage, r.sps[k - 1].cumulative_coverage);
    EXPECT_EQ(r.path_cells.size(), r.sps.size() - 1);
    for (const auto& c : r.candidates) {  // every candidate is free after inflation and reachable
      EXPECT_EQ(r.inflated.at(c.cell.x(), c.cell.y()), 0);
      EXPECT_EQ(r.reachable[c.cell.y() * r.inflated.width + c.cell.x()], 1);
    }
  }
}

TEST(PkPhase, SameSeedSameSpsAndDivision) {
  const auto g = room(6.0, 4.0, 2.5, {{{2.0, 1.0, 0.0}, {2.4, 1.4, 2.5}}});
  auto cfg = smallConfig();
  cfg.visibility = VisibilityMode::TwoD;
  const auto a = runPkPhase(g, cfg), b = runPkPhase(g, cfg);
  ASSERT_EQ(a.sps.size(), b.sps.size());
  for (std::size_t k = 0; k < a.sps.size(); ++k) EXPECT_EQ(a.sps[k].xy, b.sps[k].xy);
  cfg.seed = 2;
  const auto c = runPkPhase(g, cfg);
  EXPECT_NE(c.candidates[1].xy, a.candidates[1].xy);
  cfg.parts_x = 2;
  cfg.max_sps = 2;  // per part
  cfg.first_sp = FirstSp::Best;
  const auto d = runPkPhase(g, cfg);
  ASSERT_EQ(d.status, PkStatus::Ok);
  EXPECT_EQ(d.sps.size(), 4u);
  int west = 0;
  for (const auto& s : d.sps) west += s.xy.x() < 3.05;
  EXPECT_EQ(west, 2);
}

TEST(PkPhase, FailuresAreReasonCodes) {
  const auto g = room(6.0, 4.0, 2.5, {{{2.0, 1.0, 0.0}, {2.4, 1.4, 2.5}}});
  auto cfg = smallConfig();
  cfg.visibility = VisibilityMode::TwoD;
  cfg.start_xy = {2.05, 1.2};  // on the pillar's surface (solids are hollow surfaces)
  EXPECT_EQ(runPkPhase(g, cfg).status, PkStatus::StartOccupied);
  cfg.start_xy = {40, 1};
  EXPECT_EQ(runPkPhase(g, cfg).status, PkStatus::StartOutside);
  cfg.start_xy = {0.25, 2.0};  // 0.2 m from the wall, robot radius 0.2 + margin 0.1
  cfg.inflation_margin_m = 0.1;
  EXPECT_EQ(runPkPhase(g, cfg).status, PkStatus::StartUnreachable);
  cfg = smallConfig();
  cfg.visibility = VisibilityMode::TwoD;
  cfg.robot_radius_m = 1.5;  // nothing but the start fits
  cfg.start_xy = {3.0, 2.6};
  const auto none = runPkPhase(g, cfg);
  EXPECT_TRUE(none.status == PkStatus::StartUnreachable || none.status == PkStatus::NoCandidates) << toString(none.status);
  // A closet of a room: the start fits, but the only sample (step 2 m) falls outside the model.
  const auto tiny = room(0.8, 0.8, 2.0, {});
  auto tc = smallConfig();
  tc.visibility = VisibilityMode::TwoD;
  tc.start_xy = {0.45, 0.45};
  tc.candidate_step_m = 2.0;
  tc.candidate_offset_m = 0.0;
  const auto nc = runPkPhase(tiny, tc);
  EXPECT_EQ(nc.status, PkStatus::NoCandidates) << toString(nc.status) << " " << nc.message;
  raycast::StateGrid empty(g.geometry(), raycast::VoxelState::Free);
  EXPECT_EQ(runPkPhase(empty, smallConfig()).status, PkStatus::EmptyModel);
  auto bad = smallConfig();
  bad.candidate_step_m = 0;
  EXPECT_THROW(runPkPhase(g, bad), std::invalid_argument);
}

// Issue #18 item 1: the fast exact visibility gives the reference's sets bit for bit, from
// origins in general position, on voxel faces, edges and corners (ties of the traversal), inside
// an occupied voxel, next to walls and outside the grid, among boxes, plates and pillars.
TEST(Visibility3D, FastExactEqualsTheReferenceBitForBit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0.3, 7.7), uy(0.3, 5.7), uz(0.0, 2.2), us(0.1, 0.8);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes = {
      {{2.0, 1.0, 0.0}, {2.4, 1.4, 2.5}},     // a pillar
      {{4.0, 3.0, 0.8}, {6.0, 3.05, 1.6}},    // a thin plate in the air
      {{1.0, 4.0, 0.0}, {1.6, 4.6, 0.5}}};    // a low box
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector3d lo(ux(rng), uy(rng), uz(rng));
    boxes.push_back({lo, lo + Eigen::Vector3d(us(rng), us(rng), us(rng))});
  }
  const auto g = room(8.0, 6.0, 2.5, boxes);
  const OccupiedIndex index(g, -1e9, 1e9);
  const raycast::DenseRayCaster caster(g);
  const ExactVisibility exact(g, index);
  std::vector<Eigen::Vector3d> origins = {{3.0, 2.0, 1.0},   {3.05, 2.05, 1.05},  // a voxel corner, a centre
                                          {3.0, 2.05, 1.05}, {3.0, 2.0, 1.05},    // a face, an edge
                                          {0.25, 0.25, 1.0}, {7.8, 5.8, 2.3},     // next to walls
                                          {2.2, 1.2, 1.0},                        // inside the pillar
                                          {5.0, 3.2, 0.05},                       // in the floor
                                          {-3.0, 2.0, 1.0}};                      // outside the grid
  for (int k = 0; k < 10; ++k) origins.emplace_back(ux(rng), uy(rng), 0.2 + uz(rng));
  ExactVisibilityStats total;
  for (const auto& o : origins) {
    for (const auto& [mn, mx] : {std::pair{0.6, 60.0}, std::pair{0.0, 4.0}}) {
      const BitSet ref = visibility3DReverse(caster, index, o, mn, mx);
      ExactVisibilityStats st;
      const BitSet fast = exact.visibleFrom(o, mn, mx, &st);
      EXPECT_EQ(ref.words(), fast.words()) << "origin " << o.transpose() << " range " << mn << "-" << mx << ": "
                                           << ref.countNotIn(fast) << " missing, " << fast.countNotIn(ref) << " extra";
      EXPECT_EQ(st.visible, ref.count());
      total.hidden_faces += st.hidden_faces;
      total.proven_blocked += st.proven_blocked;
      total.casts += st.casts;
      total.in_range += st.in_range;
      total.hidden_cone += st.hidden_cone;
      total.hidden_cover += st.hidden_cover;
      total.exact_casts += st.exact_casts;
      total.walk_steps += st.walk_steps;
      total.visible += st.visible;
    }
  }
  std::printf("in_range %zu hidden_faces %zu hidden_cover %zu hidden_cone %zu proven_blocked %zu casts %zu exact_casts %zu walk_steps %zu visible %zu\n",
              total.in_range, total.hidden_faces, total.hidden_cover, total.hidden_cone, total.proven_blocked, total.casts, total.exact_casts,
              total.walk_steps, total.visible);
  // ... and it does save work: hidden faces and shadowed voxels (by the cover bound, by the cone
  // test) are found without casting; the casts start at the depth bound and jump through free
  // space (a walk from the origin crosses tens of voxels in this room, 80 voxels long);
  // the traversal ties that the origins on voxel faces, edges and corners meet go to the dense
  // caster, rarely.
  EXPECT_GT(total.hidden_faces, 0u);
  EXPECT_GT(total.hidden_cover, 0u);
  EXPECT_GT(total.hidden_cone, 0u);
  EXPECT_GT(total.proven_blocked, 0u);
  EXPECT_LT(total.casts, 3 * total.in_range);
  EXPECT_LT(total.walk_steps, 15 * total.casts);
  EXPECT_GT(total.exact_casts, 0u);
  EXPECT_LT(100 * total.exact_casts, total.casts);
}

// The first sample: with first_sample the fast exact test tries the sample rays in the reference's
// order and reports the one whose ray shows each voxel, the sample visibility3DReverse stops at,
// on a room with unknown boxes (passed through, as by the casts), from origins in general position
// and on voxel corners; the set stays the reference's.
TEST(Visibility3D, FastExactFirstSampleIsTheReferencesSample) {
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes = {{{2.0, 1.0, 0.0}, {2.4, 1.4, 2.5}},
                                                                    {{4.0, 3.0, 0.8}, {6.0, 3.05, 1.6}}};
  raycast::StateGrid g = room(8.0, 6.0, 2.5, boxes);
  const auto& geo = g.geometry();
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> ui(0, geo.size.x() - 4), uj(0, geo.size.y() - 4), uk(0, geo.size.z() - 3);
  for (int b = 0; b < 25; ++b) {  // unknown boxes (parts of a LiDAR model not seen)
    const int i0 = ui(rng), j0 = uj(rng), k0 = uk(rng);
    for (int k = k0; k < k0 + 3; ++k)
      for (int j = j0; j < j0 + 4; ++j)
        for (int i = i0; i < i0 + 4; ++i) g.set({i, j, k}, raycast::VoxelState::Unknown);
  }
  const OccupiedIndex index(g, -1e9, 1e9);
  const raycast::DenseRayCaster caster(g);
  const ExactVisibility exact(g, index);
  const double r = geo.resolution, a = 0.499 * r;
  std::size_t visible = 0, later_samples = 0;
  for (const Eigen::Vector3d& o : {Eigen::Vector3d(3.03, 2.47, 1.01), Eigen::Vector3d(3.0, 2.0, 1.0), Eigen::Vector3d(6.61, 4.92, 2.13)}) {
    ASSERT_TRUE(ExactVisibility::handles(g, o));
    std::vector<std::int8_t> first;
    const BitSet fast = exact.visibleFrom(o, 0.6, 60.0, nullptr, &first);
    EXPECT_EQ(fast.words(), visibility3DReverse(caster, index, o, 0.6, 60.0).words());
    ASSERT_EQ(first.size(), index.size());
    for (std::size_t id = 0; id < index.size(); ++id) {
      const Eigen::Vector3i& v = index.voxel(id);
      const Eigen::Vector3d c = geo.center(v);
      const double dist = (c - o).norm();
      int ref = -1;
      if (dist >= 0.6 && dist <= 60.0)
        for (int smp = 0; smp < 9 && ref < 0; ++smp) {
          const Eigen::Vector3d p = smp == 0 ? c
                                             : Eigen::Vector3d(c + Eigen::Vector3d((smp - 1) & 1 ? a : -a, (smp - 1) & 2 ? a : -a,
                                                                                   (smp - 1) & 4 ? a : -a));
          const Eigen::Vector3d d = p - o;
          const double len = d.norm();
          raycast::CastQuery q;
          q.max_range_m = len + r;
          const auto h = caster.cast(o, d / len, q);
          if (h.kind == raycast::HitKind::Occupied && h.voxel == v) ref = smp;
        }
      ASSERT_EQ(first[id], ref) << "voxel " << v.transpose() << " from " << o.transpose();
      EXPECT_EQ(fast.test(id), ref >= 0);
      visible += ref >= 0;
      later_samples += ref > 0;
    }
  }
  EXPECT_GT(visible, 1000u);
  EXPECT_GT(later_samples, 50u);  // voxels shown by a corner sample, not the centre
}

// The visibility of the candidates runs on several threads; the plan is the same on one.
TEST(PkPhase, ExactVisibilityOnThreadsEqualsOneThread) {
  const auto g = room(6.0, 4.0, 2.5, {{{2.0, 1.0, 0.0}, {2.4, 1.4, 2.5}}, {{4.0, 2.4, 0.0}, {4.4, 2.8, 2.5}}});
  auto cfg = smallConfig();
  cfg.visibility = VisibilityMode::ThreeDExact;
  cfg.threads = 1;
  const auto one = runPkPhase(g, cfg);
  cfg.threads = 3;
  std::size_t calls = 0, last = 0;
  bool monotone = true;
  const auto three = runPkPhase(g, cfg, [&](std::size_t done, std::size_t) {
    monotone &= done == last + 1;
    last = done;
    ++calls;
  });
  ASSERT_EQ(one.status, PkStatus::Ok);
  ASSERT_EQ(one.visibility.size(), three.visibility.size());
  for (std::size_t i = 0; i < one.visibility.size(); ++i) EXPECT_EQ(one.visibility[i].words(), three.visibility[i].words());
  EXPECT_EQ(one.sps.size(), three.sps.size());
  for (std::size_t k = 0; k < one.sps.size(); ++k) EXPECT_EQ(one.sps[k].candidate, three.sps[k].candidate);
  EXPECT_EQ(calls, three.candidates.size());
  EXPECT_TRUE(monotone) << "progress counts up one by one";
  // The reference casts (an external caster) give the same sets.
  const raycast::DenseRayCaster dense(g);
  const auto ref = runPkPhase(g, cfg, {}, &dense);
  for (std::size_t i = 0; i < one.visibility.size(); ++i) EXPECT_EQ(one.visibility[i].words(), ref.visibility[i].words());
}
