#include "ess/nbs/nbs.hpp"

#include <cstdio>
#include <gtest/gtest.h>

using namespace ess;
using raycast::VoxelState;

namespace {
world::GridGeometry geo(int nx, int ny, int nz, double res = 0.1) {
  world::GridGeometry g;
  g.resolution = res;
  g.size = {nx, ny, nz};
  return g;
}
void fill(raycast::StateGrid& g, Eigen::Vector3i lo, Eigen::Vector3i hi, VoxelState s) {
  for (int k = lo.z(); k <= hi.z(); ++k)
    for (int j = lo.y(); j <= hi.y(); ++j)
      for (int i = lo.x(); i <= hi.x(); ++i) g.set({i, j, k}, s);
}
}  // namespace

TEST(Gain, CountsExactlyTheUnknownVoxelsAHandMadeRaySetHits) {
  // 4 x 4 x 2 m, all free, an unknown slab at x >= 3.0 m, an occupied wall at y <= 0.5 m.
  raycast::StateGrid g(geo(40, 40, 20), VoxelState::Free);
  fill(g, {30, 0, 0}, {39, 39, 19}, VoxelState::Unknown);
  fill(g, {0, 0, 0}, {39, 4, 19}, VoxelState::Occupied);
  const Eigen::Vector3d o(1.05, 2.05, 1.05);
  // +x reaches unknown voxel (30, 20, 10); the same voxel twice counts once; -y hits the wall
  // (occupied, not counted); a ray up reaches the top of the grid (no unknown); a ray 45 deg
  // up-and-forward reaches the slab at (30, 20, 29)?: it leaves through the top at z = 2 m first.
  std::vector<Eigen::Vector3f> dirs = {{1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 0, 1},
                                       Eigen::Vector3f(1, 0, 1).normalized(), Eigen::Vector3f(1, 0.5f, 0).normalized()};
  EXPECT_EQ(nbs::gain(g, o, dirs, 0.0, 30.0, -1e9, 1e9), 2u);
  // The band keeps out the second hit? Both hits are at z = 1.05: a band above excludes them.
  EXPECT_EQ(nbs::gain(g, o, dirs, 0.0, 30.0, 1.5, 3.0), 0u);
  // A minimum range beyond the slab's distance (about 1.95 m) hides the first unknown voxels.
  EXPECT_EQ(nbs::gain(g, o, dirs, 2.5, 30.0, -1e9, 1e9), 0u);
  // A maximum range short of the slab gives nothing.
  EXPECT_EQ(nbs::gain(g, o, dirs, 0.0, 1.5, -1e9, 1e9), 0u);
}

TEST(Traversable, UnknownAndOccupiedBlockAndInflate) {
  raycast::StateGrid g(geo(50, 30, 12), VoxelState::Unknown);
  fill(g, {0, 0, 1}, {39, 29, 9}, VoxelState::Free);  // known free up to x = 4 m
  fill(g, {20, 10, 1}, {21, 11, 5}, VoxelState::Occupied);  // a post
  nbs::NbsConfig c;
  c.robot_radius_m = 0.3;
  const auto t = nbs::traversableGrid(g, c);
  EXPECT_EQ(t.at(5, 5), 0);
  EXPECT_EQ(t.at(20, 10), 1);
  EXPECT_EQ(t.at(20, 13), 1);  // within 0.3 m of the post
  EXPECT_EQ(t.at(20, 15), 0);
  EXPECT_EQ(t.at(45, 5), 1);   // unknown
  EXPECT_EQ(t.at(37, 5), 1);   // within 0.3 m of the unknown
  EXPECT_EQ(t.at(35, 5), 0);
}

TEST(NextScan, CandidatesAreValidAndTheBestSeesMostUnknown) {
  // Known free room 8 x 6 m; the static model knows the west half only.
  raycast::StateGrid dyn(geo(80, 60, 25), VoxelState::Free);
  fill(dyn, {0, 0, 0}, {79, 59, 0}, VoxelState::Occupied);  // floor
  raycast::StateGrid stat(geo(80, 60, 25), VoxelState::Unknown);
  fill(stat, {0, 0, 1}, {39, 59, 24}, VoxelState::Free);
  nbs::NbsConfig c;
  c.robot_radius_m = 0.3;
  c.min_gain = 1;
  c.neighbourhood_m = 3.0;
  c.screen_res_deg = 0;  // the thesis: the exact gain of every candidate
  c.low_gain = 0;
  const auto trav = nbs::traversableGrid(dyn, c);
  Rng rng(4);
  const auto scanner = raycast::ScannerModel::terrestrial(0.1, 1.0);
  const Eigen::Vector2d cur(2.05, 3.05);
  const auto d = nbs::decideNextScan(stat, trav, cur, scanner, c, rng);
  ASSERT_TRUE(d.found);
  ASSERT_GE(static_cast<int>(d.candidates.size()), c.min_candidates);
  for (const auto& k : d.candidates) {
    EXPECT_GE((k.xy - cur).norm(), c.min_distance_m);
    const auto cell = pk::cellOf(trav, k.xy);
    EXPECT_EQ(trav.at(cell.x(), cell.y()), 0);
    EXPECT_LE(k.gain, d.best.gain);
  }
  raycast::ScannerModel gm = scanner;
  gm.h_res_deg = gm.v_res_deg = c.gain_res_deg;
  const auto here = nbs::gain(stat, {cur.x(), cur.y(), 1.0}, raycast::directionSet(gm), scanner.min_range_m,
                              scanner.max_range_m, c.gain_z_min_m, c.gain_z_max_m);
  EXPECT_GT(d.best.gain, 0u);
  EXPECT_GE(d.best.gain, here);
  // Same seed, same decision.
  Rng rng2(4);
  const auto d2 = nbs::decideNextScan(stat, trav, cur, scanner, c, rng2);
  EXPECT_EQ(d2.best.xy, d.best.xy);
  // Everything known: no gain, no next scan.
  raycast::StateGrid known(geo(80, 60, 25), VoxelState::Free);
  Rng rng3(4);
  EXPECT_FALSE(nbs::decideNextScan(known, trav, cur, scanner, c, rng3).found);
}

TEST(NextScan, NeighbourhoodIsEnlargedWhenTooFewCandidates) {
  raycast::StateGrid dyn(geo(200, 20, 12), VoxelState::Free);  // a 20 m x 2 m corridor
  raycast::StateGrid stat(geo(200, 20, 12), VoxelState::Unknown);
  nbs::NbsConfig c;
  c.robot_radius_m = 0.2;
  c.neighbourhood_m = 0.8;
  c.min_candidates = 12;
  c.min_gain = 0;
  c.disturbance_sigma_m = 0.2;
  Rng rng(1);
  const auto d = nbs::decideNextScan(stat, nbs::traversableGrid(dyn, c), {10.05, 1.05},
                                     raycast::ScannerModel::terrestrial(0.1, 1.0), c, rng);
  EXPECT_GT(d.enlargements, 0);
  EXPECT_GT(d.neighbourhood_m, 0.8);
}

TEST(NextScan, ScreeningComputesTheExactGainOfTheCoarseBestOnly) {
  raycast::StateGrid dyn(geo(80, 60, 25), VoxelState::Free);
  fill(dyn, {0, 0, 0}, {79, 59, 0}, VoxelState::Occupied);
  raycast::StateGrid stat(geo(80, 60, 25), VoxelState::Unknown);
  fill(stat, {0, 0, 1}, {39, 59, 24}, VoxelState::Free);
  fill(stat, {50, 10, 1}, {60, 50, 24}, VoxelState::Free);
  nbs::NbsConfig c;
  c.robot_radius_m = 0.3;
  c.min_gain = 1;
  c.neighbourhood_m = 3.0;
  c.low_gain = 0;
  c.screen_res_deg = 3.0;
  c.screen_keep = 5;
  const auto trav = nbs::traversableGrid(dyn, c);
  Rng rng(4);
  const auto scanner = raycast::ScannerModel::terrestrial(0.1, 1.0);
  const auto d = nbs::decideNextScan(stat, trav, {2.05, 3.05}, scanner, c, rng);
  ASSERT_TRUE(d.found);
  ASSERT_GT(static_cast<int>(d.candidates.size()), c.screen_keep);
  raycast::ScannerModel fine = scanner, coarse = scanner;
  fine.h_res_deg = fine.v_res_deg = c.gain_res_deg;
  coarse.h_res_deg = coarse.v_res_deg = c.screen_res_deg;
  int evaluated = 0;
  std::size_t min_kept_screen = ~std::size_t{0}, max_other_screen = 0, best_exact = 0;
  for (const auto& k : d.candidates) {
    const Eigen::Vector3d o(k.xy.x(), k.xy.y(), 1.0);
    EXPECT_EQ(k.screen_gain, nbs::gain(stat, o, raycast::directionSet(coarse), scanner.min_range_m,
                                       scanner.max_range_m, c.gain_z_min_m, c.gain_z_max_m));
    if (k.evaluated) {
      ++evaluated;
      EXPECT_EQ(k.gain, nbs::gain(stat, o, raycast::directionSet(fine), scanner.min_range_m, scanner.max_range_m,
                                  c.gain_z_min_m, c.gain_z_max_m));
      min_kept_screen = std::min(min_kept_screen, k.screen_gain);
      best_exact = std::max(best_exact, k.gain);
    } else {
      EXPECT_EQ(k.gain, 0u);
      max_other_screen = std::max(max_other_screen, k.screen_gain);
    }
  }
  EXPECT_EQ(evaluated, c.screen_keep);
  EXPECT_GE(min_kept_screen, max_other_screen);  // the kept ones are the coarse best
  EXPECT_EQ(d.best.gain, best_exact);
  EXPECT_TRUE(d.best.evaluated);
}

TEST(NextScan, ALowBestGainLooksFarther) {
  // A 20 m x 6 m hall, known everywhere but a block across it at x = 15-16 m: the rays from near
  // x = 2 m hit few voxels of its face, those from a few metres away many.
  raycast::StateGrid dyn(geo(200, 60, 12), VoxelState::Free);
  raycast::StateGrid stat(geo(200, 60, 12), VoxelState::Free);
  fill(stat, {150, 0, 0}, {159, 59, 11}, VoxelState::Unknown);
  nbs::NbsConfig c;
  c.robot_radius_m = 0.2;
  c.neighbourhood_m = 3.0;
  c.min_gain = 1;
  c.screen_res_deg = 0;
  c.disturbance_sigma_m = 0.2;
  const auto trav = nbs::traversableGrid(dyn, c);
  const auto scanner = raycast::ScannerModel::terrestrial(0.1, 1.0);
  c.low_gain = 0;  // the thesis: the neighbourhood only
  Rng rng(2);
  const auto near = nbs::decideNextScan(stat, trav, {2.05, 3.05}, scanner, c, rng);
  ASSERT_TRUE(near.found);
  EXPECT_EQ(near.enlargements, 0);
  EXPECT_LT(near.best.xy.x(), 6.0);
  EXPECT_LT(near.best.gain, 400u);
  c.low_gain = 400;
  Rng rng2(2);
  const auto far = nbs::decideNextScan(stat, trav, {2.05, 3.05}, scanner, c, rng2);
  ASSERT_TRUE(far.found);
  EXPECT_GT(far.enlargements, 0);
  EXPECT_GT(far.best.xy.x(), 8.0);
  EXPECT_GE(far.best.gain, 400u);
  std::printf("near: x %.2f gain %zu; far: x %.2f gain %zu, %d enlargements\n", near.best.xy.x(), near.best.gain,
              far.best.xy.x(), far.best.gain, far.enlargements);
  EXPECT_GT(far.best.gain, near.best.gain);
}

TEST(Frontier, GoalIsOnTheKnownSideOfTheLargestCheapFrontier) {
  raycast::StateGrid dyn(geo(100, 40, 12), VoxelState::Unknown);
  fill(dyn, {0, 0, 1}, {49, 39, 9}, VoxelState::Free);  // known west half: a frontier at x = 5 m
  nbs::NbsConfig c;
  c.robot_radius_m = 0.3;
  const auto trav = nbs::traversableGrid(dyn, c);
  Eigen::Vector2d goal;
  double path = 0;
  ASSERT_TRUE(nbs::frontierGoal(dyn, trav, {1.05, 2.05}, c, goal, path));
  EXPECT_GT(goal.x(), 4.0);
  EXPECT_LT(goal.x(), 5.0);
  EXPECT_GT(path, 2.9);
  raycast::StateGrid all(geo(100, 40, 12), VoxelState::Free);
  EXPECT_FALSE(nbs::frontierGoal(all, nbs::traversableGrid(all, c), {1.05, 2.05}, c, goal, path));
}
