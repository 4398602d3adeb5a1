// ess-nav's weaknesses that the factory demo exposed (issue #15), on the simulated platform over
// memq://: goals close beside or behind the robot, which MRPT's forward PTGs circled until the
// controller's reaching timeout, and a robot standing facing a wall closer than its turning
// circle, which MRPT cannot leave (no backward PTG) and which was declared stuck again and again.
#include "nav_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace ess;
using S = ess_msgs::nav_status_t;

namespace {

struct Drive {
  const ess_msgs::nav_status_t* status = nullptr;
  double path_m = 0.0;  ///< the distance the base drove (ground truth: evaluation only)
  double time_s = 0.0;  ///< simulated
};

/// Sends goal `id` at `xy` and steps until it ends, measuring the path the base drove.
Drive driveTo(test::NavRig& rig, std::int64_t id, const Eigen::Vector2d& xy, double max_s) {
  Drive d;
  rig.goal(id, xy.x(), xy.y());
  Eigen::Vector2d last = rig.husky->base().state().gt_pose.head<2>();
  for (int k = 0; k < static_cast<int>(max_s * 100); ++k) {
    rig.step();
    const Eigen::Vector2d here = rig.husky->base().state().gt_pose.head<2>();
    d.path_m += (here - last).norm();
    last = here;
    d.time_s += 0.01;
    d.status = rig.last(id);
    if (d.status && d.status->state != S::ACTIVE) break;
  }
  return d;
}

}  // namespace

TEST(NavRecoveryTest, GoalsCloseBesideAndBehindAreReachedWithoutCircling) {
  // An empty 10 x 8 m hall; the robot at the centre facing +x; each goal relative to the start.
  // Before: MRPT's forward arcs (radius >= v/w = 0.95 m) orbited such goals.
  const std::vector<Eigen::Vector2d> goals = {{0.0, 1.2}, {0.3, -1.0}, {-1.0, 0.8}, {-2.0, 0.0}, {0.8, 0.8}};
  for (std::size_t k = 0; k < goals.size(); ++k) {
    test::NavRig rig(test::smallHall(false), {0, 0, 0});
    rig.step(50);
    const auto d = driveTo(rig, 1, goals[k], 60);
    ASSERT_TRUE(d.status);
    EXPECT_EQ(d.status->state, +S::REACHED) << "goal (" << goals[k].transpose() << "): " << d.status->message;
    // A turn on the spot and a straight drive; a loop around the goal is several metres.
    EXPECT_LT(d.path_m, goals[k].norm() + 1.0) << "goal (" << goals[k].transpose() << ") in " << d.time_s << " s";
    EXPECT_LT(d.time_s, 15.0) << "goal (" << goals[k].transpose() << ")";
    EXPECT_EQ(rig.husky->collisions(), 0u);
  }
}

TEST(NavRecoveryTest, FacingAWallCloserThanItsTurningCircleItBacksUpTurnsAndGoes) {
  // A wall 0.6 m ahead of the base (the disc collides at 0.45 m; turning on the spot sweeps
  // 0.67 m): no forward arc and no turn is free. The goal is behind the robot.
  auto scene = test::smallHall(false);
  test::addBox(scene, "wall", {0.6, -3.0, 0}, {0.9, 3.0, 2.0});
  test::NavRig rig(scene, {0, 0, 0});
  rig.step(50);
  const auto d = driveTo(rig, 1, {-3.0, 0.5}, 60);
  ASSERT_TRUE(d.status);
  EXPECT_EQ(d.status->state, +S::REACHED) << d.status->message << " at " << rig.husky->base().state().gt_pose.transpose();
  EXPECT_EQ(rig.husky->collisions(), 0u);
  EXPECT_GT(rig.min_margin_m, 0.0);
  // It backed up: some command was a reverse one.
  bool reversed = false;
  for (const auto& c : rig.cmds) reversed = reversed || c.v_mps < -0.05;
  EXPECT_TRUE(reversed);
}
