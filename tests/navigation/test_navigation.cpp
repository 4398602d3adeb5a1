// The navigation module alone (no LCM): the traversability grid and its floor-reflection filter,
// the global path and its obstacle cost, MRPT's reactive path following closed over a simple
// kinematic robot, stuck detection and the checkpoints.
#include "ess/navigation/assist.hpp"
#include "ess/navigation/grid.hpp"
#include "ess/navigation/planner.hpp"
#include "ess/navigation/progress.hpp"
#include "ess/navigation/reactive.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <queue>
#include <random>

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
    obstaclesAround(g, pose, rc.ref_distance_m, in.obstacles);  // the thinned points ess-nav gives MRPT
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

namespace {
/// The reference clearance: Dijkstra over the 8-connected cells from every obstacle (the previous
/// implementation's transform), capped.
std::vector<float> referenceClearance(const Grid& g, float cap) {
  const int nx = g.nx(), ny = g.ny();
  std::vector<float> d(static_cast<std::size_t>(nx) * ny, cap);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  for (int c = 0; c < nx * ny; ++c)
    if (g.at(c % nx, c / nx) == Cell::Obstacle) d[static_cast<std::size_t>(c)] = 0, q.push({0.f, c});
  const float a = static_cast<float>(g.resolution()), b = a * std::sqrt(2.f);
  while (!q.empty()) {
    const auto [dc, c] = q.top();
    q.pop();
    if (dc > d[static_cast<std::size_t>(c)]) continue;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int i = c % nx + dx, j = c / nx + dy;
        if ((!dx && !dy) || i < 0 || j < 0 || i >= nx || j >= ny) continue;
        const float nd = dc + ((dx && dy) ? b : a);
        if (nd < d[static_cast<std::size_t>(j) * nx + i]) d[static_cast<std::size_t>(j) * nx + i] = nd, q.push({nd, j * nx + i});
      }
  }
  return d;
}

void randomBoxes(Grid& g, std::uint32_t seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(g.xMin(), g.xMax()), y(g.yMin(), g.yMax()), s(0.05, 1.5);
  for (int k = 0; k < n; ++k) {
    const double cx = x(rng), cy = y(rng);
    g.fillRect(cx, cy, cx + s(rng), cy + s(rng), Cell::Obstacle);
  }
}
}  // namespace

TEST(PlannerTest, TwoPassClearanceEqualsTheDijkstraTransform) {
  Grid g(0, 30, 0, 20, 0.1);
  randomBoxes(g, 7, 60);
  for (float cap : {0.8f, 2.0f, 50.0f}) {
    const auto ours = clearance(g, cap), ref = referenceClearance(g, cap);
    ASSERT_EQ(ours.size(), ref.size());
    std::size_t differ = 0, capped = 0;
    for (std::size_t c = 0; c < ref.size(); ++c) {
      differ += std::abs(ours[c] - ref[c]) > 1e-4f;
      capped += ref[c] >= cap;
    }
    EXPECT_EQ(differ, 0u) << "cap " << cap;
    if (cap < 10) {
      EXPECT_GT(capped, 0u);  // the cap was exercised
    }
  }
}

TEST(PlannerTest, IncrementalMapUpdateGivesTheSamePlanAsARecompute) {
  Grid g(0, 40, 0, 20, 0.1);
  randomBoxes(g, 3, 80);
  g.fillRect(0, 0, 6, 6, Cell::Free);
  g.fillRect(34, 14, 40, 20, Cell::Free);
  PlannerConfig cfg;
  Planner kept(cfg);
  ASSERT_TRUE(kept.plan(g, {2, 2}, {38, 18}).ok());
  const std::size_t full = kept.cellsRecomputed();
  EXPECT_EQ(full, static_cast<std::size_t>(g.nx()) * g.ny());
  // A scan changes a few cells (a new obstacle, a cleared one): the kept planner updates a window.
  LocalGrid local;
  for (int i = 150; i < 160; ++i) local.cells.push_back({i, 100, Cell::Obstacle});
  local.cells.push_back({20, 80, g.at(20, 80) == Cell::Obstacle ? Cell::Free : Cell::Obstacle});
  local.cells.push_back({21, 21, g.at(21, 21)});  // unchanged: not in the window
  const CellWindow w = merge(g, local);
  EXPECT_EQ(w.i0, 20);
  EXPECT_EQ(w.i1, 159);
  EXPECT_EQ(w.j1, 100);
  kept.mapChanged(w);
  const auto a = kept.plan(g, {2, 2}, {38, 18});
  EXPECT_LT(kept.cellsRecomputed() - full, full);  // less than a full recompute
  Planner fresh(cfg);
  const auto b = fresh.plan(g, {2, 2}, {38, 18});
  ASSERT_TRUE(a.ok() && b.ok()) << a.reason << b.reason;
  EXPECT_EQ(kept.field(), fresh.field());
  EXPECT_EQ(a.path, b.path);
  EXPECT_EQ(merge(g, local).empty(), true);  // the same verdicts again change nothing
  // A* (octile heuristic) finds a path of the same cost as Dijkstra with fewer cells expanded.
  PlannerConfig dij = cfg;
  dij.use_heuristic = false;
  const auto c = planPath(g, {2, 2}, {38, 18}, dij);
  ASSERT_TRUE(c.ok());
  EXPECT_NEAR(a.length_m, c.length_m, 0.5);
  EXPECT_LT(a.expanded, c.expanded);
}

TEST(ReactiveTest, ObstaclePointsAreTheBoundaryWithinReachInTheRobotFrame) {
  Grid g(0, 10, 0, 10, 0.1);
  g.fillRect(5.0, 4.0, 5.95, 4.95, Cell::Obstacle);  // a 10 x 10 cell block
  g.fillRect(9.0, 9.0, 9.5, 9.5, Cell::Obstacle);    // beyond reach
  std::vector<Eigen::Vector2f> pts(1000, Eigen::Vector2f::Zero());
  obstaclesAround(g, Eigen::Vector3d(3.0, 4.5, M_PI / 2), 4.0, pts);
  EXPECT_EQ(pts.size(), 36u);  // the block's 100 cells: its 36 boundary cells
  for (const auto& p : pts) {
    // Robot frame, yaw 90 deg: the block (x 5..6 in the world) lies to the right (y < 0).
    EXPECT_LT(p.y(), -1.9f);
    EXPECT_GT(p.y(), -3.0f);
    EXPECT_LE(p.norm(), 4.0f);
  }
}

// The turn-and-back-up assist around MRPT (issue #15): its free-space checks and its modes.
TEST(TurnAssistTest, TurnsTowardAWaypointBehindBacksUpWhenBoxedInAndOtherwisePassesMrptOn) {
  AssistConfig c;  // the Husky's rectangle with its margin: 0.495 x 0.455 half sizes
  TurnAssist a(c);
  const std::vector<Eigen::Vector2f> open;
  const Eigen::Vector2d far(30, 30);  // the goal, beyond the final approach
  // Ahead of the robot: MRPT's command, unchanged.
  auto s = a.step(0.0, {0, 0, 0}, {3, 0.5}, open, 0.8, 0.1, far);
  EXPECT_EQ(s.mode, AssistMode::Mrpt);
  EXPECT_DOUBLE_EQ(s.v_mps, 0.8);
  EXPECT_DOUBLE_EQ(s.w_radps, 0.1);
  // Behind and to the left: a turn on the spot to the left, until the heading is within 15 deg.
  s = a.step(0.1, {0, 0, 0}, {-2, 0.5}, open, 0.8, 0.1, far);
  EXPECT_EQ(s.mode, AssistMode::Turning);
  EXPECT_EQ(s.v_mps, 0.0);
  EXPECT_GT(s.w_radps, 0.5);
  s = a.step(0.2, {0, 0, 2.0}, {-2, 0.5}, open, 0.8, 0.1, far);  // still 25 deg off
  EXPECT_EQ(s.mode, AssistMode::Turning);
  s = a.step(0.3, {0, 0, M_PI - 0.24}, {-2, 0.5}, open, 0.8, 0.1, far);  // within 1 deg
  EXPECT_EQ(s.mode, AssistMode::Mrpt);
  EXPECT_EQ(a.turns(), 1);

  // A wall 0.6 m ahead: the turn is not free (it sweeps 0.67 m + 0.05), the rear is.
  std::vector<Eigen::Vector2f> wall;
  for (float y = -2; y <= 2; y += 0.1f) wall.emplace_back(0.6f, y);
  EXPECT_FALSE(a.turnFree(wall));
  EXPECT_TRUE(a.rearFree(wall, 0.6));
  a.reset();
  s = a.step(1.0, {0, 0, 0}, {-2, 0}, wall, 0, 0, far);
  EXPECT_EQ(s.mode, AssistMode::BackingUp);
  EXPECT_LT(s.v_mps, 0.0);
  EXPECT_EQ(s.w_radps, 0.0);
  // Backed 0.3 m: the wall is 0.9 m ahead, the turn is free: it turns.
  for (auto& p : wall) p.x() += 0.3f;
  s = a.step(2.2, {-0.3, 0, 0}, {-2, 0}, wall, 0, 0, far);
  EXPECT_EQ(s.mode, AssistMode::Turning);
  EXPECT_EQ(a.backups(), 1);

  // A point beside the body does not block backing up; one behind the rear edge does.
  EXPECT_TRUE(a.rearFree({{0.0f, -0.49f}}, 0.6));
  EXPECT_FALSE(a.rearFree({{-0.8f, 0.2f}}, 0.6));
  EXPECT_TRUE(a.rearFree({{-1.3f, 0.2f}}, 0.6));  // beyond the reversal
  // Boxed in front and behind: MRPT's (zero) command; the stuck detection decides.
  std::vector<Eigen::Vector2f> box = wall;
  box.emplace_back(-0.7f, 0.0f);
  a.reset();
  for (auto& p : box) if (p.x() > 0) p.x() = 0.6f;
  s = a.step(5.0, {0, 0, 0}, {-2, 0}, box, 0, 0, far);
  EXPECT_EQ(s.mode, AssistMode::Mrpt);
  EXPECT_EQ(s.v_mps, 0.0);
  // At most max_backups per goal.
  a.reset();
  std::vector<Eigen::Vector2f> near_wall;
  for (float y = -2; y <= 2; y += 0.1f) near_wall.emplace_back(0.6f, y);
  for (int k = 0; k < 5; ++k) {
    a.step(10.0 + 2 * k, {0, 0, 0}, {-2, 0}, near_wall, 0, 0, far);
    a.step(10.0 + 2 * k + 0.1, {-0.7, 0, 0}, {-2, 0}, near_wall, 0, 0, far);  // backed its distance
  }
  EXPECT_EQ(a.backups(), c.max_backups);
  // The last metre: straight to the goal when the way is free, after a turn toward it; MRPT's
  // (dithering) command is not used. An obstacle on the way: MRPT's.
  a.reset();
  s = a.step(20.0, {0, 0, 0}, {0.3, -0.2}, open, 0.0, 0.45, {0.3, -0.2});  // 34 deg to the right
  EXPECT_EQ(s.mode, AssistMode::Final);
  EXPECT_EQ(s.v_mps, 0.0);
  EXPECT_LT(s.w_radps, -0.5);
  s = a.step(20.1, {0, 0, -0.55}, {0.3, -0.2}, open, 0.0, 0.45, {0.3, -0.2});
  EXPECT_EQ(s.mode, AssistMode::Final);
  EXPECT_GT(s.v_mps, 0.05);
  EXPECT_NEAR(s.w_radps, 0.0, 0.1);
  EXPECT_FALSE(a.wayFree({{0.2f, 0.0f}}, {0.8, 0.0}));
  EXPECT_TRUE(a.wayFree({{0.2f, 0.8f}}, {0.8, 0.0}));
  s = a.step(20.2, {0, 0, 0}, {0.8, 0.0}, {{0.2f, 0.0f}}, 0.3, 0.1, {0.8, 0.0});
  EXPECT_EQ(s.mode, AssistMode::Mrpt);
  EXPECT_DOUBLE_EQ(s.v_mps, 0.3);
  AssistConfig bad;
  bad.align_start_deg = 10;
  bad.align_stop_deg = 20;
  EXPECT_THROW(TurnAssist{bad}, std::invalid_argument);
}
