// Fault injection (issue #16 item 3), in-process: the [faults] section's grammar and its
// ESS_FAULTS round trip, the injector's draws (fractions, seeds, exempt channels, per-channel
// overrides, blackout windows), the Bus dropping and holding messages over memq://, the
// newest-wins rule of state streams, the kill schedule, and the deployment file's [faults] with
// ess-launch's --fault over it.
#include "ess/common/error.hpp"
#include "ess/launch/deployment.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/world_faults.hpp"
#include "scene_util.hpp"
#include "test_util.hpp"

#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <thread>

using namespace ess;
using nodes::FaultConfig;
using nodes::FaultInjector;

namespace {
FaultConfig faults(const std::string& body) { return nodes::parseFaults("[faults]\n" + body, "t.ini"); }

std::string errorOf(const std::string& body) {
  try {
    faults(body);
  } catch (const ParseError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Faults, NothingIsInjectedUnlessAsked) {
  EXPECT_FALSE(FaultConfig{}.any());
  EXPECT_FALSE(faults("").any());
  EXPECT_TRUE(faults("drop = 0.1\n").any());
  EXPECT_TRUE(faults("kill_period_s = 600\n").any());
  EXPECT_TRUE(faults("blackout = LOCALIZATION_POSE:1:2\n").any());
}

TEST(Faults, TheTextOfEssFaultsReadsBackToTheSameConfig) {
  FaultConfig f;
  f.drop = 0.1;
  f.drop_channels = {"NAV_GOAL:0.5", "SCAN_DONE:0"};
  f.delay = 0.25;
  f.delay_ms = 150;
  f.blackout = {"LOCALIZATION_POSE:60:10"};
  f.scan_fail = 0.2;
  f.kill_period_s = 600;
  f.seed = 12345678901234ULL;
  const FaultConfig g = nodes::parseFaults(nodes::formatFaults(f), "ESS_FAULTS");
  EXPECT_EQ(nodes::formatFaults(g), nodes::formatFaults(f));
  EXPECT_EQ(g.drop_channels, f.drop_channels);
  EXPECT_EQ(g.seed, f.seed);
  EXPECT_DOUBLE_EQ(g.dropOn("NAV_GOAL"), 0.5);
  EXPECT_DOUBLE_EQ(g.dropOn("SCAN_DONE"), 0.0);
  EXPECT_DOUBLE_EQ(g.dropOn("LIDAR_SCAN"), 0.1);
  EXPECT_DOUBLE_EQ(g.dropOn("SIM_CLOCK"), 0.0);  // exempt by default
}

TEST(Faults, AMalformedKeyOrWordIsAnErrorNamingTheFileLineAndKey) {
  EXPECT_NE(errorOf("drop = 1.5\n").find("t.ini:2"), std::string::npos) << errorOf("drop = 1.5\n");
  EXPECT_NE(errorOf("dorp = 0.1\n").find("drop"), std::string::npos);  // the nearest key suggested
  EXPECT_NE(errorOf("drop_channels = NAV_GOAL\n").find("CHANNEL:FRACTION"), std::string::npos);
  EXPECT_NE(errorOf("drop_channels = NAV_GOAL:2\n").find("[0, 1]"), std::string::npos);
  EXPECT_NE(errorOf("drop_channels = A:0.1 A:0.2\n").find("twice"), std::string::npos);
  EXPECT_NE(errorOf("blackout = LOCALIZATION_POSE:x:1\n").find("not a number"), std::string::npos);
  EXPECT_NE(errorOf("blackout = LOCALIZATION_POSE:1:0\n").find("DURATION_S > 0"), std::string::npos);
  setenv("ESS_FAULTS", "[faults]\ndrop = 2\n", 1);
  try {
    nodes::faultsFromEnv();
    ADD_FAILURE() << "no error";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("ESS_FAULTS"), std::string::npos) << e.what();
  }
  unsetenv("ESS_FAULTS");
  EXPECT_FALSE(nodes::faultsFromEnv().any());
}

TEST(Faults, TheInjectorDropsTheFractionAskedPerChannelAndTheSameSeedDrawsTheSame) {
  FaultInjector a(faults("drop = 0.1\ndrop_channels = NAV_GOAL:0.5\nseed = 7\n")),
      b(faults("drop = 0.1\ndrop_channels = NAV_GOAL:0.5\nseed = 7\n")), c(faults("drop = 0.1\nseed = 8\n"));
  const int n = 200000;
  int same = 0, same_c = 0;
  for (int i = 0; i < n; ++i) {
    const auto va = a.decide("LIDAR_SCAN", 0), vb = b.decide("LIDAR_SCAN", 0), vc = c.decide("LIDAR_SCAN", 0);
    same += va == vb;
    same_c += va == vc;
    for (auto* x : {&a, &b}) {
      x->decide("NAV_GOAL", 0);
      x->decide("SIM_CLOCK", 0);
    }
  }
  EXPECT_EQ(same, n);
  EXPECT_LT(same_c, n);  // another seed, other draws
  const auto& k = a.counts();
  EXPECT_NEAR(static_cast<double>(k.at("LIDAR_SCAN").dropped) / n, 0.1, 0.003);
  EXPECT_NEAR(static_cast<double>(k.at("NAV_GOAL").dropped) / n, 0.5, 0.005);
  EXPECT_EQ(k.at("SIM_CLOCK").dropped, 0u);
  EXPECT_EQ(k.at("SIM_CLOCK").received, static_cast<std::uint64_t>(n));
  EXPECT_NE(a.summary().find("of " + std::to_string(3 * n) + " messages"), std::string::npos) << a.summary();
}

TEST(Faults, ABlackoutLosesEveryMessageOfItsChannelInItsWindowOnly) {
  FaultInjector f(faults("blackout = LOCALIZATION_POSE:10:5\n"));
  EXPECT_EQ(f.decide("LOCALIZATION_POSE", 9.99), FaultInjector::Verdict::Deliver);
  EXPECT_EQ(f.decide("LOCALIZATION_POSE", 10.0), FaultInjector::Verdict::Drop);
  EXPECT_EQ(f.decide("LOCALIZATION_POSE", 14.99), FaultInjector::Verdict::Drop);
  EXPECT_EQ(f.decide("ODOMETRY", 12.0), FaultInjector::Verdict::Deliver);
  EXPECT_EQ(f.decide("LOCALIZATION_POSE", 15.0), FaultInjector::Verdict::Deliver);
  EXPECT_EQ(f.counts().at("LOCALIZATION_POSE").blacked_out, 2u);
}

TEST(Faults, TheBusLosesAndHoldsBackWhatItReceives) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "t");
  std::vector<std::int64_t> goals, beats;
  bus.subscribe<ess_msgs::nav_goal_t>("NAV_GOAL", [&](const ess_msgs::nav_goal_t& g) { goals.push_back(g.goal_id); });
  bus.subscribe<ess_msgs::heartbeat_t>("HEARTBEAT", [&](const ess_msgs::heartbeat_t& h) { beats.push_back(h.seq); });
  bus.setFaults(faults("drop_channels = NAV_GOAL:1\ndelay_channels = HEARTBEAT:1\ndelay_ms = 100\n"));
  ASSERT_NE(bus.faults(), nullptr);
  auto goal = [](std::int64_t id) {
    ess_msgs::nav_goal_t g{};
    g.version = g.kVersion;
    g.goal_id = id;
    g.tolerance_m = 0.3;
    return g;
  };
  auto beat = [](std::int64_t seq) {
    ess_msgs::heartbeat_t h{};
    h.version = h.kVersion;
    h.process = "p";
    h.seq = seq;
    h.pid = 1;
    h.health = h.OK;
    h.status = "ok";
    return h;
  };
  ASSERT_TRUE(bus.publish("NAV_GOAL", goal(1)));
  ASSERT_TRUE(bus.publish("HEARTBEAT", beat(1)));
  ASSERT_TRUE(bus.publish("HEARTBEAT", beat(2)));
  bus.drain();
  EXPECT_TRUE(goals.empty());  // every goal lost
  EXPECT_TRUE(beats.empty());  // held back
  EXPECT_GE(bus.msUntilDue(), 50);
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  bus.drain();
  EXPECT_EQ(beats, (std::vector<std::int64_t>{1, 2}));  // then delivered, in order
  EXPECT_EQ(bus.msUntilDue(), -1);
  bus.setFaults({});  // off again: delivered at once
  ASSERT_TRUE(bus.publish("NAV_GOAL", goal(2)));
  bus.drain();
  EXPECT_EQ(goals, (std::vector<std::int64_t>{2}));
  EXPECT_EQ(bus.faults(), nullptr);
}

TEST(Faults, AStateStreamKeepsItsNewestMessageAndAcceptsARestartedStream) {
  nodes::NewestOnly s(5'000'000);
  EXPECT_TRUE(s.accept(10'000'000));
  EXPECT_TRUE(s.accept(10'100'000));
  EXPECT_FALSE(s.accept(10'050'000));  // late
  EXPECT_TRUE(s.accept(10'100'000));   // repeated: harmless
  EXPECT_TRUE(s.accept(10'200'000));
  EXPECT_FALSE(s.accept(6'000'000));   // 4.2 s late: still stale
  EXPECT_TRUE(s.accept(100));          // 10.2 s back: a stream that started again
  EXPECT_EQ(s.stale(), 2u);
}

TEST(Faults, TheKillScheduleFiresOnceInEveryPeriodAndTheSameSeedGivesTheSameTimes) {
  nodes::KillSchedule a(600, 3), b(600, 3), c(600, 4);
  bool differs = false;
  for (int k = 0; k < 50; ++k) {
    EXPECT_GE(a.next(), 600.0 * k);
    EXPECT_LT(a.next(), 600.0 * (k + 1));
    EXPECT_DOUBLE_EQ(a.next(), b.next());
    differs |= a.next() != c.next();
    const auto pa = a.fire(7), pb = b.fire(7);
    c.fire(7);
    EXPECT_LT(pa, 7u);
    EXPECT_EQ(pa, pb);
  }
  EXPECT_TRUE(differs);
  EXPECT_NE(nodes::deriveSeed(1, "slam", 0), nodes::deriveSeed(1, "slam", 1));
  EXPECT_NE(nodes::deriveSeed(1, "slam", 0), nodes::deriveSeed(1, "nav", 0));
  EXPECT_EQ(nodes::deriveSeed(1, "slam", 0), nodes::deriveSeed(1, "slam", 0));
}

TEST(Faults, TheDeploymentFilesSectionAndFaultOptionsOverIt) {
  test::TempDir t;
  test::writeText(t / "d.ini", "[deploy]\nlogger = false\nprocesses = a\n[a]\ncommand = /bin/a\n[faults]\ndrop = 0.05\nseed = 9\n");
  const auto d = launch::readDeployment(t / "d.ini", {}, t / "run");
  EXPECT_DOUBLE_EQ(d.faults.drop, 0.05);
  EXPECT_EQ(d.faults.seed, 9u);
  const auto o = launch::readDeployment(t / "d.ini", {}, t / "run", "drop=0.1,kill_period_s=600");
  EXPECT_DOUBLE_EQ(o.faults.drop, 0.1);
  EXPECT_DOUBLE_EQ(o.faults.kill_period_s, 600);
  EXPECT_EQ(o.faults.seed, 9u);
  std::ostringstream out;
  launch::describe(o, out);
  EXPECT_NE(out.str().find("fault injection on"), std::string::npos) << out.str();
  try {
    launch::readDeployment(t / "d.ini", {}, t / "run", "dorp=0.1");
    ADD_FAILURE() << "no error";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("--fault"), std::string::npos) << e.what();
  }
  test::writeText(t / "e.ini", "[deploy]\nlogger = false\nprocesses = a\n[a]\ncommand = /bin/a\n[faults]\nkill_period = 600\n");
  try {
    launch::readDeployment(t / "e.ini", {}, t / "run");
    ADD_FAILURE() << "no error";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("e.ini:7"), std::string::npos) << e.what();
  }
  EXPECT_NE(launch::printDeployFile(t / "d.ini").find("kill_period_s"), std::string::npos);
}

// The world's faults (a blocked path, a marker that moved): their words, their errors, and what
// the renderer's LiDAR sees: nothing before the obstacle's time, the box after it; each reported
// once in the process's fault JSON.
TEST(Faults, ABlockedPathAndAMovedMarkerAreReadCheckedAndTheLidarSeesTheObstacleFromItsTime) {
  const FaultConfig f = faults("block = 1.5:0:1.0:10\nmove_marker = 3:0.5:-0.25\n");
  EXPECT_TRUE(f.any());
  ASSERT_EQ(f.obstacles().size(), 1u);
  EXPECT_DOUBLE_EQ(f.obstacles()[0].x_m, 1.5);
  EXPECT_DOUBLE_EQ(f.obstacles()[0].size_m, 1.0);
  EXPECT_DOUBLE_EQ(f.obstacles()[0].start_s, 10);
  ASSERT_EQ(f.markerMoves().size(), 1u);
  EXPECT_EQ(f.markerMoves()[0].id, 3);
  EXPECT_DOUBLE_EQ(f.markerMoves()[0].dy_m, -0.25);
  EXPECT_NE(errorOf("block = 1:2:3\n").find("X:Y:SIZE_M:START_S"), std::string::npos) << errorOf("block = 1:2:3\n");
  EXPECT_NE(errorOf("block = 1:2:0:3\n").find("SIZE_M > 0"), std::string::npos);
  EXPECT_NE(errorOf("move_marker = 3:0.5\n").find("ID:DX_M:DY_M"), std::string::npos);
  EXPECT_NE(errorOf("move_marker = 1.5:0:0\n").find("tag id"), std::string::npos);
  EXPECT_NE(errorOf("move_marker = 3:0:0 3:1:1\n").find("twice"), std::string::npos);

  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "renderer");
  bus.setFaults(f);
  const world::Scene hall = test::smallHall(false);
  nodes::BlockedHallLidar lidar(hall, sim::ScanSpec::lidar(1.0, 1.0), false, 1, bus);
  sensors::RangeImage r;
  // The beam straight ahead (+x) at the LiDAR's height from (-2, 0): the east wall at 7 m, then the
  // box's west face at 3 m.
  const Eigen::Isometry3d pose(Eigen::Translation3d(-2, 0, 0.8));
  const auto ahead = [&] {
    lidar.render(pose, r);
    float best = 1e9f;
    for (int row = 0; row < r.rows; ++row)
      for (int col = 0; col < r.cols; ++col) {
        const Eigen::Vector3f d = r.direction(row, col);
        const float rng = r.range_m[static_cast<std::size_t>(row) * r.cols + col];
        if (d.x() > 0.999f && rng > 0) best = std::min(best, rng);
      }
    return best;
  };
  EXPECT_NEAR(ahead(), 7.0f, 0.05f);
  lidar.advance(9'900'000);  // before its time
  EXPECT_EQ(lidar.obstaclesPlaced(), 0u);
  EXPECT_NEAR(ahead(), 7.0f, 0.05f);
  lidar.advance(10'000'000);
  EXPECT_EQ(lidar.obstaclesPlaced(), 1u);
  EXPECT_NEAR(ahead(), 3.0f, 0.05f);
  lidar.advance(20'000'000);  // once
  EXPECT_EQ(bus.faults()->total().obstacles_placed, 1u);
  const std::string js = bus.faults()->json("renderer");
  EXPECT_NE(js.find("\"events\": [{\"what\": \"obstacle\", \"sim_s\": 10"), std::string::npos) << js;

  // A moved marker: displaced, reported; an id not in the list moves nothing.
  struct M {
    int id;
    std::string name;
    Eigen::Isometry3d pose;
  };
  std::vector<M> markers = {{3, "m3", Eigen::Isometry3d(Eigen::Translation3d(1, 2, 1.2))}, {4, "m4", Eigen::Isometry3d::Identity()}};
  nodes::moveMarkers(markers, bus, "markers.ini");
  EXPECT_TRUE(markers[0].pose.translation().isApprox(Eigen::Vector3d(1.5, 1.75, 1.2)));
  EXPECT_TRUE(markers[1].pose.translation().isApprox(Eigen::Vector3d::Zero()));
  EXPECT_EQ(bus.faults()->total().markers_moved, 1u);
}
