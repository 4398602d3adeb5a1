// The navigation module alone (no LCM): the traversability grid and its floor-reflection filter,
// the global path and its obstacle cost, MRPT's reactive path following closed over a simple
// kinematic robot, stuck detection and the checkpoints.
#include "ess/navigation/grid.hpp"
#include "ess/navigation/planner.hpp"
#include "ess/navigation/progress.hpp"
#include "ess/navigation/reactive.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

using namespace ess::navigation;

namespace {
/// Points of a vertical box face sampled as a LiDAR would, plus floor points around.
std::vector<Eigen::Vector3f> scene(bool reflections) {
  std::vector<Eigen::Vector3f> pts;
  for (double x = -4; x <= 4; x += 0.05)
    for (double y = -4; y <= 4; y += 0.05)
      if (!(reflections && std::abs(x + 2) < 0.3 && y > -3 && y < -2)) pts.emplace_back(x, y, 0.0f);
  for (double y = -1; y <= 1; y += 0.05)
    for (double z = 0; z <= 1.0; z += 0.05) pts.emplace_back(2.0f, y, z);  // a wall at x = 2
  if (reflections)
    for (double x = -2.25; x <= -1.75; x += 0.05)
      for (double y = -2.95; y <= -2.05; y += 0.05) pts.emplace_back(x, y, -0.6f);  // a mirror image below the floor
  return pts;
}
}  // namespace

TEST(TraversabilityTest, WallIsObstacleFloorIsFreeReflectionsDropped) {
  Grid g(-5, 5, -5, 5, 0.1);
  TraversabilityConfig cfg;
  const auto local = localTraversability(g, scene(true), {0, 0}, cfg);
  merge(g, local);
  EXPECT_EQ(g.atPoint({2.02, 0.0}), Cell::Obstacle);
  EXPECT_EQ(g.atPoint({0.0, 0.0}), Cell::Free);
  EXPECT_NE(g.atPoint({-2.0, -2.5}), Cell::Obstacle);  // the reflection made no obstacle
  EXPECT_GT(local.reflections_dropped, 0u);
  EXPECT_EQ(g.atPoint({4.8, 4.8}), Cell::Unknown);  // never observed
  // Without the filter the reflection would be a step (the floor filter is what keeps it free).
  TraversabilityConfig nofilter = cfg;
  nofilter.floor_tolerance_m = 10;
  Grid g2(-5, 5, -5, 5, 0.1);
  merge(g2, localTraversability(g2, scene(true), {0, 0}, nofilter));
  int ring = 0;
  for (double x = -2.4; x <= -1.6; x += 0.1)
    for (double y = -3.1; y <= -1.9; y += 0.1) ring += g2.atPoint({x, y}) == Cell::Obstacle;
  EXPECT_GT(ring, 5);
  for (double x = -2.4; x <= -1.6; x += 0.1)
    for (double y = -3.1; y <= -1.9; y += 0.1) EXPECT_NE(g.atPoint({x, y}), Cell::Obstacle);
  g.clear();
  EXPECT_EQ(g.count(Cell::Unknown), static_cast<std::size_t>(g.nx() * g.ny()));
}

TEST(PlannerTest, PathAvoidsObstaclesAndKeepsClearance) {
  Grid g(0, 20, 0, 10, 0.1);
  g.fillRect(9.5, 0, 10.5, 7, Cell::Obstacle);  // a wall with a gap at the top (y 7..10)
  PlannerConfig cfg;
  const auto r = planPath(g, {2, 2}, {18, 2}, cfg);
  ASSERT_TRUE(r.ok()) << r.reason;
  const auto field = clearance(g, 5.0);
  double min_clear = 1e9, max_y = 0;
  for (const auto& p : r.path) {
    min_clear = std::min(min_clear, clearanceAt(g, field, p));
    max_y = std::max(max_y, p.y());
  }
  EXPECT_GE(min_clear, cfg.robot_radius_m - 1e-6);
  EXPECT_GT(max_y, 7.0);  // through the gap
  // The obstacle cost makes it longer than the plain shortest path but farther from the wall.
  PlannerConfig plain = cfg;
  plain.cost_weight = 0;
  plain.use_heuristic = false;
  const auto s = planPath(g, {2, 2}, {18, 2}, plain);
  ASSERT_TRUE(s.ok());
  EXPECT_LE(s.length_m, r.length_m + 1e-9);
  // Bad goals say why.
  EXPECT_EQ(planPath(g, {2, 2}, {30, 2}, cfg).status, PlanStatus::GoalOutside);
  EXPECT_EQ(planPath(g, {2, 2}, {10, 2}, cfg).status, PlanStatus::GoalBlocked);
  g.fillRect(9.5, 0, 10.5, 10, Cell::Obstacle);
  EXPECT_EQ(planPath(g, {2, 2}, {18, 2}, cfg).status, PlanStatus::Unreachable);
}

TEST(ProgressTest, StuckOnlyWhileCommandingAndCheckpointsAlongThePath) {
  ProgressConfig cfg;
  cfg.stuck_time_s = 2;
  ProgressMonitor m(cfg);
  m.reset(0, {0, 0}, 10);
  for (int k = 1; k <= 50; ++k) EXPECT_FALSE(m.update(k * 0.1, {k * 0.1, 0}, 10 - k * 0.1, 0.5, 0));
  EXPECT_GE(m.checkpoints().size(), 4u);
  // Standing still without a command is not stuck.
  for (int k = 51; k <= 100; ++k) EXPECT_FALSE(m.update(k * 0.1, {5, 0}, 5, 0, 0));
  // Commanding motion without moving is.
  bool stuck = false;
  for (int k = 101; k <= 140; ++k) stuck = m.update(k * 0.1, {5, 0}, 5, 0.5, 0);
  EXPECT_TRUE(stuck);
  const auto cp = m.checkpoint({5, 0}, 1.0);
  ASSERT_TRUE(cp);
  EXPECT_LE(cp->x(), 4.0 + 1e-9);
  EXPECT_GE(cp->x(), 3.0);
}

TEST(ReactiveTest, MrptFollowsThePathAroundAWallWithoutContact) {
  Grid g(0, 14, 0, 8, 0.1);
  g.fillRect(6.5, 0, 7.0, 5.0, Cell::Obstacle);
  PlannerConfig pc;
  const Eigen::Vector2d goal(12, 2);
  const auto plan = planPath(g, {2, 2}, goal, pc);
  ASSERT_TRUE(plan.ok());
  ReactiveConfig rc;
  ReactiveFollower f(rc);
  f.follow(plan.path, 0.3);
  Eigen::Vector3d pose(2, 2, 0);
  double v = 0, w = 0, min_clear = 1e9;
  const auto field = clearance(g, 5.0);
  ReactiveOutput out;
  const double dt = 0.1;
  int k = 0;
  for (; k < 600; ++k) {
    ReactiveInput in;
    in.time_s = k * dt;
    in.pose = pose;
    in.v_mps = v;
    in.w_radps = w;
    const double c = std::cos(pose.z()), s = std::sin(pose.z());
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i)
        if (g.at(i, j) == Cell::Obstacle) {
          const Eigen::Vector2d p = g.centre(i, j) - pose.head<2>();
          if (p.norm() < rc.ref_distance_m) in.obstacles.emplace_back(c * p.x() + s * p.y(), -s * p.x() + c * p.y());
        }
    out = f.step(in);
    if (out.state != ReactiveState::Navigating) break;
    v = out.v_mps;
    w = out.w_radps;
    pose.z() += w * dt;
    pose.x() += v * std::cos(pose.z()) * dt;
    pose.y() += v * std::sin(pose.z()) * dt;
    min_clear = std::min(min_clear, clearanceAt(g, field, pose.head<2>()));
  }
  EXPECT_EQ(out.state, ReactiveState::Reached) << out.error << " after " << k << " steps at " << pose.transpose();
  EXPECT_LT((pose.head<2>() - goal).norm(), 0.5);
  EXPECT_GT(min_clear, 0.34);  // half the Husky's width: no contact
  // The module writes no file: MRPT's PTG collision-grid cache (ReacNavGrid_*.dat.gz) is kept off.
  for (const char* f : {"ReacNavGrid_000.dat.gz", "ReacNavGrid_001.dat.gz"}) EXPECT_FALSE(std::filesystem::exists(f)) << f;
}
