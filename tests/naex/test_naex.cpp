// The Naex-like baseline's pure parts (issue #15 item 3, Sec. 2.6): the 2 cm point map keeps one
// centroid per voxel; frontier cells clustered, unreachable clusters told apart, the goal chosen by
// reward over path cost; the explorer's follower: re-planning, timeouts, the backup to the
// previous checkpoint when stuck, the budget and the return to the start.
#include "ess/naex/explorer.hpp"
#include "ess/naex/frontier.hpp"
#include "ess/naex/point_map.hpp"
#include "ess/navigation/planner.hpp"

#include <gtest/gtest.h>

using namespace ess;
using navigation::Cell;

namespace {

// A 20 x 10 m grid, all free, with unknown rectangles (and optionally a wall at x = 10).
navigation::Grid world(bool wall) {
  navigation::Grid g(0, 20, 0, 10, 0.1);
  g.fillRect(0, 0, 20, 10, Cell::Free);
  g.fillRect(3.0, 4.5, 3.5, 5.0, Cell::Unknown);   // A: small, near
  g.fillRect(15.0, 2.0, 18.0, 8.0, Cell::Unknown);  // B: large, far
  if (wall) g.fillRect(9.9, 0, 10.1, 10, Cell::Obstacle);
  return g;
}

naex::FrontierConfig cfg() {
  naex::FrontierConfig c;
  c.margin_m = 0.5;
  return c;
}

}  // namespace

TEST(NaexPointMapTest, OnePointPerVoxelAtTheCentroid) {
  naex::PointMap m(0.02);
  m.add(std::vector<Eigen::Vector3f>{{0.001f, 0.001f, 0.001f}, {0.019f, 0.011f, 0.005f}, {0.03f, 0.0f, 0.0f}, {-0.001f, 0.0f, 0.0f}});
  EXPECT_EQ(m.size(), 3u);
  EXPECT_EQ(m.pointsAdded(), 4u);
  const auto p = m.points();
  ASSERT_EQ(p.size(), 3u);
  bool found = false;
  for (const auto& q : p)
    if ((q - Eigen::Vector3f(0.010f, 0.006f, 0.003f)).norm() < 1e-6f) found = true;
  EXPECT_TRUE(found) << "the first voxel's centroid";
  EXPECT_THROW(naex::PointMap(0.0), std::invalid_argument);
}

TEST(NaexFrontierTest, ClustersAreFoundAndTheBestRewardOverCostIsChosen) {
  const auto g = world(false);
  const auto field = navigation::clearance(g, 2.0);
  const auto r = naex::findFrontiers(g, field, {1.0, 5.0}, cfg());
  ASSERT_EQ(r.clusters.size(), 2u);
  // In raster order of their first cell: B starts at y = 2, A at y = 4.5.
  const auto& B = r.clusters[0];
  const auto& A = r.clusters[1];
  EXPECT_NEAR(A.centroid.x(), 3.25, 0.1);
  EXPECT_NEAR(B.centroid.x(), 16.5, 0.1);
  EXPECT_GT(B.cells.size(), 4 * A.cells.size());
  EXPECT_TRUE(A.reachable);
  EXPECT_TRUE(B.reachable);
  EXPECT_LT(A.path_m, B.path_m);
  // The far large cluster wins by reward / (path + offset) ...
  ASSERT_TRUE(r.chosen());
  EXPECT_EQ(r.best, 0);
  EXPECT_NEAR(r.chosen()->score, B.reward / (B.path_m + cfg().cost_offset_m), 1e-9);
  // ... the near one when size counts less (reward = cells^0.3).
  auto c = cfg();
  c.reward_exponent = 0.3;
  const auto r2 = naex::findFrontiers(g, field, {1.0, 5.0}, c);
  EXPECT_EQ(r2.best, 1);
  // The goal of a cluster is reachable, within goal_search_m of it, near its centroid.
  EXPECT_LT((A.goal - A.centroid).norm(), 1.0);
  EXPECT_EQ(g.atPoint(A.goal), Cell::Free);
}

TEST(NaexFrontierTest, AWallMakesTheFarClusterUnreachableAndSmallOrIgnoredClustersDrop) {
  const auto g = world(true);
  const auto field = navigation::clearance(g, 2.0);
  const auto r = naex::findFrontiers(g, field, {1.0, 5.0}, cfg());
  ASSERT_EQ(r.clusters.size(), 2u);
  EXPECT_FALSE(r.clusters[0].reachable);
  EXPECT_TRUE(r.clusters[1].reachable);
  EXPECT_EQ(r.best, 1);
  // Frontier cells near a visited goal are ignored: nothing reachable is left.
  const auto r2 = naex::findFrontiers(g, field, {1.0, 5.0}, cfg(), {{3.25, 4.75}});
  EXPECT_EQ(r2.clusters.size(), 1u);
  EXPECT_EQ(r2.best, -1);
  // A single unknown cell makes a cluster of 4 frontier cells: below min_cluster_cells.
  navigation::Grid h(0, 5, 0, 5, 0.1);
  h.fillRect(0, 0, 5, 5, Cell::Free);
  h.set(25, 25, Cell::Unknown);
  auto c = cfg();
  c.min_cluster_cells = 5;
  const auto r3 = naex::findFrontiers(h, navigation::clearance(h, 2.0), {1.0, 1.0}, c);
  EXPECT_EQ(r3.frontier_cells, 4u);
  EXPECT_TRUE(r3.clusters.empty());
}

namespace {
naex::ExplorerConfig ecfg() {
  naex::ExplorerConfig c;
  c.frontier = cfg();
  c.goal_timeout_s = 30;
  c.replan_period_s = 1.0;
  return c;
}
// Drives the explorer's pose along a straight line from a to b at 0.1 m steps.
double walk(naex::Explorer& e, double t, Eigen::Vector2d a, Eigen::Vector2d b) {
  const int n = static_cast<int>((b - a).norm() / 0.1);
  for (int k = 1; k <= n; ++k) e.pose(t += 0.1, a + (b - a) * (static_cast<double>(k) / n));
  return t;
}
}  // namespace

TEST(NaexExplorerTest, StuckBacksUpToThePreviousCheckpointThenExploresOn) {
  const auto g = world(false);
  const auto field = navigation::clearance(g, 2.0);
  naex::Explorer e(ecfg(), {1.0, 5.0});
  e.pose(0, {1.0, 5.0});
  auto a = e.step(0, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_GT(a.xy.x(), 13.0);  // cluster B
  const Eigen::Vector2d first = a.xy;
  double t = walk(e, 0, {1.0, 5.0}, {6.0, 5.0});
  EXPECT_EQ(e.step(t, g, field).kind, naex::Action::None);  // still following, B still there
  e.goalEnded(naex::GoalOutcome::Stuck);                      // no checkpoint from the navigation
  a = e.step(t, g, field);
  ASSERT_EQ(a.kind, naex::Action::Reverse);  // first backwards, away from what it ran into
  EXPECT_GT(a.seconds, 0.0);
  EXPECT_GT(a.speed_mps, 0.0);
  a = e.step(t, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_EQ(e.phase(), naex::Phase::BackingUp);
  EXPECT_LT(a.xy.x(), 6.0 - 0.9);  // a checkpoint at least the spacing behind
  EXPECT_GT(a.xy.x(), 4.0);        // the previous one, not the start
  EXPECT_EQ(e.stats().backups, 1);
  t = walk(e, t, {6.0, 5.0}, a.xy);
  e.goalEnded(naex::GoalOutcome::Reached);
  a = e.step(t, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_EQ(e.phase(), naex::Phase::Exploring);
  EXPECT_GT((a.xy - first).norm(), 1.0);  // the stuck goal's frontier is not taken again
  // With the navigation's checkpoint, it backs up there.
  e.goalEnded(naex::GoalOutcome::Stuck, Eigen::Vector2d(2.5, 5.5));
  ASSERT_EQ(e.step(t, g, field).kind, naex::Action::Reverse);
  a = e.step(t, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_EQ(e.phase(), naex::Phase::BackingUp);
  EXPECT_NEAR((a.xy - Eigen::Vector2d(2.5, 5.5)).norm(), 0.0, 1e-12);
}

TEST(NaexExplorerTest, ReplansTimesOutSpendsItsBudgetAndReturnsToTheStart) {
  auto g = world(false);
  auto field = navigation::clearance(g, 2.0);
  auto c = ecfg();
  c.max_path_m = 8.0;
  naex::Explorer e(c, {1.0, 5.0});
  e.pose(0, {1.0, 5.0});
  auto a = e.step(0, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  // B is seen meanwhile: at the next re-plan the goal is given up for A.
  g.fillRect(15.0, 2.0, 18.0, 8.0, Cell::Free);
  field = navigation::clearance(g, 2.0);
  a = e.step(0.5, g, field);
  EXPECT_EQ(a.kind, naex::Action::None);  // before the re-plan period
  a = e.step(1.5, g, field);
  ASSERT_EQ(a.kind, naex::Action::Cancel);
  EXPECT_EQ(a.why, "its frontier is explored");
  e.goalEnded(naex::GoalOutcome::Cancelled);
  a = e.step(1.5, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_NEAR(a.xy.x(), 3.25, 1.6);  // A
  // Not reached in goal_timeout_s: cancelled.
  a = e.step(40, g, field);
  ASSERT_EQ(a.kind, naex::Action::Cancel);
  EXPECT_EQ(a.why, "timeout");
  EXPECT_EQ(e.stats().timeouts, 1);
  e.goalEnded(naex::GoalOutcome::Cancelled);
  // A timed-out goal's frontier is ignored: nothing reachable is left: back to the start.
  double t = walk(e, 40, {1.0, 5.0}, {5.0, 5.0});
  a = e.step(t, g, field);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_EQ(e.phase(), naex::Phase::Returning);
  EXPECT_EQ(e.stats().end_reason, "no reachable frontier");
  EXPECT_NEAR((a.xy - Eigen::Vector2d(1.0, 5.0)).norm(), 0.0, 1e-12);
  t = walk(e, t, {5.0, 5.0}, {1.0, 5.0});
  e.goalEnded(naex::GoalOutcome::Reached);
  EXPECT_EQ(e.phase(), naex::Phase::Done);
  EXPECT_TRUE(e.stats().returned);
  EXPECT_EQ(e.step(t, g, field).kind, naex::Action::None);

  // The path budget: spent while a goal is followed, the goal is cancelled and the robot returns.
  auto g2 = world(false);
  const auto f2 = navigation::clearance(g2, 2.0);
  naex::Explorer b(c, {1.0, 5.0});
  b.pose(0, {1.0, 5.0});
  ASSERT_EQ(b.step(0, g2, f2).kind, naex::Action::SendGoal);
  t = walk(b, 0, {1.0, 5.0}, {9.5, 5.0});
  a = b.step(t, g2, f2);
  ASSERT_EQ(a.kind, naex::Action::Cancel);
  EXPECT_EQ(b.stats().end_reason, "path budget");
  b.goalEnded(naex::GoalOutcome::Cancelled);
  a = b.step(t + 0.5, g2, f2);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);
  EXPECT_EQ(b.phase(), naex::Phase::Returning);
  // Stuck on the way back: it reverses, then tries the way back again.
  b.goalEnded(naex::GoalOutcome::Stuck);
  ASSERT_EQ(b.step(t + 5, g2, f2).kind, naex::Action::Reverse);
  a = b.step(t + 8, g2, f2);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);  // a checkpoint of its path, at least 2 m behind
  EXPECT_LT(a.xy.x(), 9.5 - 1.9);
  EXPECT_GT(a.xy.x(), 1.5);
  EXPECT_EQ(b.phase(), naex::Phase::Returning);
  b.goalEnded(naex::GoalOutcome::Reached);
  a = b.step(t + 12, g2, f2);
  ASSERT_EQ(a.kind, naex::Action::SendGoal);  // then the way back again
  EXPECT_NEAR((a.xy - Eigen::Vector2d(1.0, 5.0)).norm(), 0.0, 1e-12);
}
