// ess-nav's node on the simulated platform over memq:// (issue #14): goals in the cell world
// reached without contact, the goal handshake and its refusals, a stale pose stopping the base,
// points placed with the localization pose (never the scan's truth pose), an invisible barrier
// giving STUCK with a checkpoint, and the processes never subscribing to GROUND_TRUTH_POSE.
#include "nav_rig.hpp"

#include "ess/common/cli.hpp"
#include "ess/nodes/controller.hpp"
#include "ess/nodes/teleop.hpp"

#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/teleop_t.hpp>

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
  bus.publish(msgs::kLidarScan, bridge::toLcm(test::wallAheadScan(1.5f, p.utime)));
  bus.drain();
  EXPECT_EQ(nav.scansUsed(), 1u);
  EXPECT_EQ(nav.grid().atPoint({-0.5, 1.0}), navigation::Cell::Obstacle);  // 1.5 m ahead of the localization pose
  EXPECT_NE(nav.grid().atPoint({4.5, -3.0}), navigation::Cell::Obstacle);  // not where the truth pose would put it
}

TEST(NavNodeTest, ASweepIsPlacedWithThePoseOfItsOwnTimeWhichComesAfterIt) {
  // The localization publishes a sweep's pose after the sweep: placing it with the newest pose
  // the node had would put the wall where the previous pose says (here 2 m off).
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  nodes::SimClock clock(bus, {});
  nodes::NavNode nav(bus, test::navConfig(test::smallHall()));
  clock.publishTick();
  bus.drain();
  auto pose = [&](std::int64_t utime, double x, double y) { test::publishLocalizationPose(bus, utime, x, y); };
  pose(100000, -2, -2);                                                       // the previous sweep's
  bus.publish(msgs::kLidarScan, bridge::toLcm(test::wallAheadScan(1.5f, 200000)));
  bus.drain();
  EXPECT_EQ(nav.scansUsed(), 0u);  // it waits for its pose
  pose(200000, -2, 0);
  EXPECT_EQ(nav.scansUsed(), 1u);
  EXPECT_EQ(nav.grid().atPoint({-0.5, 0.0}), navigation::Cell::Obstacle);   // 1.5 m ahead of its own pose
  EXPECT_NE(nav.grid().atPoint({-0.5, -2.0}), navigation::Cell::Obstacle);  // not ahead of the previous one
  // A sweep between two poses: at the pose interpolated to its time ((-2, -1) at 150 ms).
  bus.publish(msgs::kLidarScan, bridge::toLcm(test::wallAheadScan(1.5f, 150000)));
  bus.drain();
  EXPECT_EQ(nav.scansUsed(), 2u);
  EXPECT_EQ(nav.grid().atPoint({-0.5, -1.0}), navigation::Cell::Obstacle);
  // A sweep with no pose near its time (the poses around it 0.7 s apart) is dropped, not placed.
  pose(900000, 2, 2);
  bus.publish(msgs::kLidarScan, bridge::toLcm(test::wallAheadScan(1.5f, 550000)));
  bus.drain();
  EXPECT_EQ(nav.scansUsed(), 2u);
  EXPECT_EQ(nav.scansDropped(), 1u);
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

TEST(NavNodeTest, OnTheWallClockItDrivesIgnoresSimClockAndAStalePoseStopsTheBase) {
  // The field: ess-nav on the system's steady clock ([clock] source = wall), here an injected
  // clock that starts at 7000 s while the simulator's SIM_CLOCK starts at 0.
  auto scene = test::smallHall();
  test::NavRig rig(scene, {-3.5, 0, 0}, nullptr, {}, /*on_wall_clock=*/true);
  EXPECT_EQ(rig.nav->time().source(), nodes::ClockSource::Wall);
  rig.step(50);
  rig.goal(1, 1.5, 2.5);
  ASSERT_TRUE(rig.last(1));
  EXPECT_EQ(rig.last(1)->state, +S::ACTIVE) << rig.last(1)->message;
  EXPECT_EQ(rig.last(1)->utime, rig.wall_us);  // its time is the wall clock's, not the simulator's
  EXPECT_LT(rig.clock.nowUs(), 1'000'000);
  rig.step(150);
  EXPECT_GT(std::abs(rig.husky->base().state().v_mps), 0.1);
  ASSERT_FALSE(rig.cmds.empty());
  EXPECT_GE(rig.cmds.back().utime, 7'000'000'000);
  // The wall clock stands still while SIM_CLOCK goes on: the node does not step (it never follows
  // SIM_CLOCK), so no command comes from it.
  rig.wall_frozen = true;
  std::size_t n = rig.cmds.size();
  rig.step(50);
  EXPECT_EQ(rig.cmds.size(), n);
  rig.wall_frozen = false;
  // No LOCALIZATION_POSE for 0.5 s of the wall clock: zero commands, the goal holds and says why.
  rig.loc->paused = true;
  rig.step(60);
  n = rig.cmds.size();
  rig.step(100);
  ASSERT_GT(rig.cmds.size(), n);
  for (std::size_t k = n; k < rig.cmds.size(); ++k) EXPECT_EQ(rig.cmds[k].v_mps, 0.0) << "motion on stale data";
  EXPECT_EQ(rig.last(1)->reason, +S::REASON_STALE_POSE);
  rig.loc->paused = false;
  const auto* s = rig.runGoal(1, 60);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, +S::REACHED) << s->message;
  EXPECT_EQ(rig.husky->collisions(), 0u);
}

TEST(NodeClockTest, WallClockTicksOnPollAndTheControllerAndTeleopTakeTheirTimeFromIt) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  std::int64_t wall = 5'000'000;
  std::vector<std::pair<std::int64_t, std::int64_t>> ticks;
  nodes::WallTime t(bus, [&](std::int64_t u, std::int64_t step) { ticks.emplace_back(u, step); }, 10000, [&] { return wall; });
  t.poll();  // the first poll ticks
  wall += 4000;
  t.poll();  // not yet a tick period
  wall += 26000;
  t.poll();  // 30 ms since the last tick: one tick, its step says so
  ASSERT_EQ(ticks.size(), 2u);
  EXPECT_EQ(ticks[0].first, 5'000'000);
  EXPECT_EQ(ticks[1].first, 5'030'000);
  EXPECT_EQ(ticks[1].second, 30000);
  EXPECT_EQ(bus.work().handled, 2);
  // [clock] source and --clock-source.
  nodes::NodesParams p;
  EXPECT_EQ(p.node_clock.source, nodes::ClockSource::Sim);
  EXPECT_EQ(nodes::clockOption(p, "wall").source, nodes::ClockSource::Wall);
  EXPECT_EQ(nodes::clockOption(p, "").source, nodes::ClockSource::Sim);
  EXPECT_THROW(nodes::clockOption(p, "gps"), UsageError);
  p.node_clock.source = nodes::ClockSource::Wall;
  p.applySensors();
  EXPECT_EQ(p.nav.clock.source, nodes::ClockSource::Wall);
  EXPECT_EQ(p.controller.clock.source, nodes::ClockSource::Wall);
  EXPECT_EQ(p.teleop.clock.source, nodes::ClockSource::Wall);
  // The controller and teleop on the wall clock: their messages carry its time, SIM_CLOCK is not read.
  std::vector<ess_msgs::mission_state_t> states;
  std::vector<ess_msgs::teleop_t> pads;
  bus.subscribe<ess_msgs::mission_state_t>(msgs::kMissionState, [&](const ess_msgs::mission_state_t& m) { states.push_back(m); });
  bus.subscribe<ess_msgs::teleop_t>(msgs::kTeleop, [&](const ess_msgs::teleop_t& m) { pads.push_back(m); });
  nodes::ControllerConfig cc;
  cc.clock.source = nodes::ClockSource::Wall;
  cc.autostart = false;
  nodes::ControllerNode ctl(bus, cc, {0, 0}, [&] { return wall; });
  nodes::TeleopConfig tc;
  tc.clock.source = nodes::ClockSource::Wall;
  nodes::RecordedPadStream pad({}, false);
  nodes::TeleopNode tel(bus, tc, pad, [&] { return wall; });
  for (int k = 0; k < 150; ++k) {
    wall += 10000;
    ctl.time().poll();
    tel.time().poll();
    bus.drain();
  }
  ASSERT_FALSE(states.empty());
  ASSERT_FALSE(pads.empty());
  EXPECT_GE(states.back().utime, 5'030'000);
  EXPECT_GE(pads.back().utime, 5'030'000);
  const auto& ch = bus.subscribedChannels();  // the nodes' and this test's: none is SIM_CLOCK
  EXPECT_EQ(std::count(ch.begin(), ch.end(), std::string(msgs::kSimClock)), 0);
}
