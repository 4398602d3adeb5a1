// ess-nav's node on the simulated platform over memq:// (issue #14): goals in the cell world
// reached without contact, the goal handshake and its refusals, a stale pose stopping the base,
// points placed with the localization pose (never the scan's truth pose), an invisible barrier
// giving STUCK with a checkpoint, and the processes never subscribing to GROUND_TRUTH_POSE.
#include "nav_rig.hpp"

#include "ess/nodes/controller.hpp"
#include "ess/nodes/teleop.hpp"

#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/nav_command_t.hpp>

#include <gtest/gtest.h>

#include <algorithm>

using namespace ess;
using S = ess_msgs::nav_status_t;

namespace {
world::Scene cellWorld() { return nodes::loadScene(std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell"); }
}  // namespace

TEST(NavNodeTest, ReachesGoalsInTheCellWorldWithoutContact) {
  const auto scene = cellWorld();
  const Eigen::Vector3d start(scene.hall.start_xy.x(), scene.hall.start_xy.y(), 0.0);
  test::NavRig rig(scene, start);
  rig.step(50);  // poses and scans arrive
  // (The simulated base collides with each object's convex x-y hull, the LiDAR sees the real shape:
  // these goals keep the paths off the robot arms' hulls, which reach into space the LiDAR sees free.)
  const std::vector<Eigen::Vector2d> goals = {{-5.0, 0.0}, {0.0, 3.9}, {5.2, 3.8}};
  std::int64_t id = 1;
  for (const auto& g : goals) {
    ASSERT_TRUE(rig.map.collision(g, 0.7).empty()) << "goal (" << g.transpose() << ") is not free";
    rig.goal(id, g.x(), g.y());
    const auto* first = rig.last(id);
    ASSERT_TRUE(first);
    EXPECT_EQ(first->state, +S::ACTIVE) << first->message;  // the confirmation
    const auto* s = rig.runGoal(id, 90);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->state, +S::REACHED) << "goal " << id << ": " << s->message << " at " << rig.husky->base().state().gt_pose.transpose();
    EXPECT_LT((rig.husky->base().state().gt_pose.head<2>() - g).norm(), 0.45);
    ++id;
  }
  EXPECT_EQ(rig.husky->collisions(), 0u);
  EXPECT_GT(rig.min_margin_m, 0.0);  // never touching
  EXPECT_GT(rig.nav->scansUsed(), 100u);
  EXPECT_GT(rig.nav->grid().count(navigation::Cell::Obstacle), 500u);
  // ess-nav, ess-controller and ess-teleop never read the ground truth.
  lcm::LCM lcm("memq://");
  nodes::Bus a(lcm, "nav"), b(lcm, "controller"), c(lcm, "teleop");
  nodes::NavNode nav(a, test::navConfig(scene));
  nodes::ControllerNode ctl(b, nodes::ControllerConfig{}, {0, 0});
  nodes::RecordedPadStream pad({}, false);
  nodes::TeleopNode tel(c, nodes::TeleopConfig{}, pad);
  for (const auto* bus : {&a, &b, &c}) {
    const auto& ch = bus->subscribedChannels();
    EXPECT_EQ(std::count(ch.begin(), ch.end(), std::string(msgs::kGroundTruthPose)), 0) << bus->process();
    EXPECT_EQ(std::count(ch.begin(), ch.end(), std::string(msgs::kLocalizationPose)), bus == &c ? 0 : 1) << bus->process();
  }
}

TEST(NavNodeTest, BadGoalsGetAClearStatusAndAStalePoseStopsTheBase) {
  auto scene = test::smallHall();
  test::NavRig rig(scene, {-3.5, 0, 0});
  rig.step(50);
  rig.goal(1, 40, 0);  // outside the map
  ASSERT_TRUE(rig.last(1));
  EXPECT_EQ(rig.last(1)->state, +S::FAILED);
  EXPECT_EQ(rig.last(1)->reason, +S::REASON_OUTSIDE_MAP);
  rig.goal(2, 3.15, 0);  // inside the box (its face seen by the LiDAR by now)
  EXPECT_EQ(rig.last(2)->state, +S::FAILED);
  EXPECT_EQ(rig.last(2)->reason, +S::REASON_IN_OBSTACLE) << rig.last(2)->message;
  rig.goal(3, 1.5, 2.5);
  EXPECT_EQ(rig.last(3)->state, +S::ACTIVE);
  rig.goal(4, -3, -2);  // another while 3 is active
  EXPECT_EQ(rig.last(4)->state, +S::FAILED);
  EXPECT_EQ(rig.last(4)->reason, +S::REASON_BUSY);
  rig.step(150);  // 1.5 s: driving
  EXPECT_GT(std::abs(rig.husky->base().state().v_mps), 0.1);
  // The localization stops: within 0.5 s + a control period the base is commanded to stop, and
  // holds still while the pose is stale; the goal says why.
  rig.loc->paused = true;
  rig.step(60);
  const std::size_t n = rig.cmds.size();
  rig.step(200);
  ASSERT_GT(rig.cmds.size(), n);
  for (std::size_t k = n; k < rig.cmds.size(); ++k) EXPECT_EQ(rig.cmds[k].v_mps, 0.0) << "motion on stale data";
  EXPECT_NEAR(rig.husky->base().state().v_mps, 0.0, 1e-9);
  EXPECT_EQ(rig.last(3)->state, +S::ACTIVE);
  EXPECT_EQ(rig.last(3)->reason, +S::REASON_STALE_POSE);
  rig.goal(5, 0, -2);  // a new goal on a stale pose
  EXPECT_EQ(rig.last(5)->reason, +S::REASON_BUSY);
  // The pose is back: the goal goes on and is reached.
  rig.loc->paused = false;
  const auto* s = rig.runGoal(3, 60);
  EXPECT_EQ(s->state, +S::REACHED) << s->message;
  rig.loc->paused = true;
  rig.step(100);
  rig.goal(6, 0, -2);
  EXPECT_EQ(rig.last(6)->reason, +S::REASON_STALE_POSE);
  // Cancel and clear.
  rig.loc->paused = false;
  rig.step(10);
  rig.goal(7, -3, -2);
  ASSERT_EQ(rig.last(7)->state, +S::ACTIVE);
  ess_msgs::nav_command_t c;
  c.version = c.kVersion;
  c.utime = rig.clock.nowUs();
  c.command = c.CANCEL;
  c.goal_id = 7;
  c.requester = "test";
  rig.bus.publish(msgs::kNavCommand, c);
  rig.bus.drain();
  EXPECT_EQ(rig.last(7)->state, +S::CANCELLED);
  c.command = c.CLEAR_MAP;
  rig.bus.publish(msgs::kNavCommand, c);
  rig.bus.drain();
  EXPECT_EQ(rig.nav->grid().count(navigation::Cell::Obstacle), 0u);
  EXPECT_EQ(rig.husky->collisions(), 0u);
}

TEST(NavNodeTest, PointsArePlacedWithTheLocalizationPoseNotTheScansTruthPose) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  nodes::SimClock clock(bus, {});
  auto cfg = test::navConfig(test::smallHall());
  nodes::NavNode nav(bus, cfg);
  clock.publishTick();
  bus.drain();
  bridge::PoseWithCov p;
  p.utime = clock.nowUs();
  p.pose = bridge::fromPlanar(-2, 1, 0);
  bus.publish(msgs::kLocalizationPose, bridge::toLcm(p));
  // A scan whose sensor_position (the simulator's truth) says (+3, -3): a wall 1.5 m ahead.
  sensors::RangeImage r;
  r.rows = 3;
  r.cols = 90;
  r.elevation_rad = {-0.1f, 0.0f, 0.1f};
  r.range_m.assign(270, 0.f);
  for (int row = 0; row < 3; ++row)
    for (int col = -3; col <= 3; ++col) {
      const int c = (col + 90) % 90;
      r.range_m[static_cast<std::size_t>(row) * 90 + c] = 1.5f / std::cos(r.elevation_rad[row]) / std::cos(c * 2 * M_PI / 90);
    }
  r.sensor_pose_world = bridge::fromPlanar(3, -3, 1.0, 0.8);
  bus.publish(msgs::kLidarScan, bridge::toLcm(r));
  bus.drain();
  EXPECT_EQ(nav.scansUsed(), 1u);
  EXPECT_EQ(nav.grid().atPoint({-0.5, 1.0}), navigation::Cell::Obstacle);  // 1.5 m ahead of the localization pose
  EXPECT_NE(nav.grid().atPoint({4.5, -3.0}), navigation::Cell::Obstacle);  // not where the truth pose would put it
}

TEST(NavNodeTest, AnInvisibleBarrierGivesStuckWithACheckpointBehind) {
  // A hall with a barrier the LiDAR does not see (glass): the base runs into it and cannot move.
  auto scene = test::smallHall(false);
  test::NavRig rig(scene, {-4, 0, 0}, nullptr, [](nodes::CollisionMap& m) {
    m.addPolygon({{1.0, -4}, {1.3, -4}, {1.3, 4}, {1.0, 4}}, "glass");
  });
  rig.step(30);
  rig.goal(1, 3.5, 0);
  ASSERT_EQ(rig.last(1)->state, +S::ACTIVE);
  const auto* s = rig.runGoal(1, 60);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, +S::FAILED);
  EXPECT_EQ(s->reason, +S::REASON_STUCK) << s->message;
  ASSERT_TRUE(s->has_checkpoint);
  EXPECT_LT(s->checkpoint_x_m, rig.husky->base().state().gt_pose.x() - 0.9);  // at least a checkpoint spacing back
  EXPECT_GT(s->checkpoint_x_m, -4.5);
  EXPECT_GE(rig.husky->collisions(), 1u);
}
