// Issue #11 "Hardening": on the robot's LAN any host can publish on any channel, so a message's
// values are checked as carefully as its bytes. Each test publishes what a forger (or a failing
// disk) would produce, raw where Bus::publish would refuse it, and checks that the processes'
// classes go on with their real work.
#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "rigs.hpp"

#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_request_t.hpp>
#include <ess_msgs/sim_ack_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <regex>
#include <stdexcept>
#include <thread>
#include <unistd.h>

using namespace ess;
using test::exactHusky;
using test::LeicaRig;
using test::publishRaw;
using test::Rig;

namespace {

ess_msgs::sim_clock_t clockTick(std::int64_t utime, std::int64_t tick) {
  ess_msgs::sim_clock_t m;
  m.version = m.kVersion;
  m.utime = utime;
  m.step_us = 10000;
  m.tick = tick;
  m.rate = 1.0;
  m.lockstep = false;
  m.paused = false;
  return m;
}

/// The Husky and the renderer (a light LiDAR) on the small hall.
struct RendererRig : Rig {
  world::Scene scene = test::smallHall();
  sim::MeshScene mesh = sim::MeshScene::fromScene(scene);
  nodes::HuskySim husky{bus, exactHusky(), nodes::CollisionMap::fromScene(scene)};
  sensors::EmbreeLidar lidar{mesh, sim::ScanSpec::lidar(4.0, 4.0), false, 1};
  nodes::RendererNode renderer;
  explicit RendererRig(nodes::RendererConfig cfg = {}, nodes::RendererNode::MapHook map = {})
      : renderer(bus, cfg, lidar, nullptr, std::move(map)) {}
};

}  // namespace

// --- 1: the simulation clock ------------------------------------------------------------------

TEST(HardeningClockTest, AForgedJumpForwardDoesNotFreezeTheSimulation) {
  RendererRig rig;
  rig.tick(20);
  const auto scans0 = rig.renderer.scans();
  publishRaw(rig.lcm, msgs::kSimClock, clockTick(1'000'000'000'000'000'000LL, 21));
  rig.bus.drain();
  rig.tick(100);  // 1 s of the real clock: ~10 LiDAR scans
  EXPECT_GE(rig.renderer.scans() - scans0, 9u) << "the renderer's schedule jumped with the forged tick";
  EXPECT_EQ(rig.husky.time().nowUs(), rig.clock.nowUs() - 10000) << "the Husky follows the real clock";
  EXPECT_EQ(rig.husky.time().ignoredTicks(), 1u);
}

TEST(HardeningClockTest, ATickBackIsIgnoredButARealRestartIsFollowed) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "participant");
  std::vector<std::int64_t> seen;
  nodes::SimTime t(bus, [&](std::int64_t u, std::int64_t) { seen.push_back(u); });
  for (int i = 0; i < 20; ++i) publishRaw(lcm, msgs::kSimClock, clockTick(i * 10000, i));
  bus.drain();
  publishRaw(lcm, msgs::kSimClock, clockTick(0, 0));  // one forged "restart"
  for (int i = 20; i < 25; ++i) publishRaw(lcm, msgs::kSimClock, clockTick(i * 10000, i));
  bus.drain();
  ASSERT_EQ(seen.size(), 25u);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GT(seen[i], seen[i - 1]) << "tick " << i;
  // A clock that really restarted keeps ticking from its new start: followed after a few ticks.
  for (int i = 0; i < 30; ++i) publishRaw(lcm, msgs::kSimClock, clockTick(i * 10000, i));
  bus.drain();
  EXPECT_EQ(t.nowUs(), 290000);
  EXPECT_EQ(t.ignoredTicks(), 1u + nodes::SimTime::kConfirmTicks - 1);
}

// --- 1b: the heartbeat says when the work stops; 16: it cannot be forged -----------------------

TEST(HardeningHeartbeatTest, ReportsAWorkLoopThatRunsButDoesNothing) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "participant");
  bool failing = true;
  nodes::SimTime t(bus, [&](std::int64_t, std::int64_t) {
    if (failing) throw std::runtime_error("cannot render");
  });
  nodes::Heartbeat hb(bus, "participant", 0.0, 0.05);
  std::vector<ess_msgs::heartbeat_t> beats;
  bus.subscribe<ess_msgs::heartbeat_t>(msgs::kHeartbeat, [&](const ess_msgs::heartbeat_t& h) { beats.push_back(h); });
  std::int64_t tick = 0;
  auto ticks = [&](int n) {
    for (int i = 0; i < n; ++i, ++tick) publishRaw(lcm, msgs::kSimClock, clockTick(tick * 10000, tick));
    bus.drain();
  };
  ticks(3);
  hb.poll(t.nowUs(), "rendering");
  bus.drain();
  ASSERT_EQ(beats.size(), 1u);
  EXPECT_EQ(beats.back().health, +ess_msgs::heartbeat_t::OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  ticks(3);
  hb.poll(t.nowUs(), "rendering");
  bus.drain();
  ASSERT_EQ(beats.size(), 2u);
  EXPECT_EQ(beats.back().health, +ess_msgs::heartbeat_t::FAILED);
  EXPECT_EQ(beats.back().status.rfind("stalled: ", 0), 0u) << beats.back().status;
  EXPECT_EQ(beats.back().progress, 0);
  EXPECT_TRUE(hb.stalled());
  failing = false;  // works again
  ticks(2);
  hb.poll(t.nowUs(), "rendering");
  bus.drain();
  EXPECT_EQ(beats.back().health, +ess_msgs::heartbeat_t::OK);
  EXPECT_EQ(beats.back().progress, 2);
  // Idle (no ticks at all) is not a stall.
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  hb.poll(t.nowUs(), "rendering");
  bus.drain();
  EXPECT_EQ(beats.back().health, +ess_msgs::heartbeat_t::OK);
}

TEST(HardeningHeartbeatTest, CarriesThePidAPerStartTokenAndAnAuthOnlyTheKeyHolderCanCompute) {
  // SipHash-2-4's reference vectors (key 00..0f; messages "" and 00..0e).
  nodes::HeartbeatKey key;
  for (int i = 0; i < 16; ++i) key[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
  std::uint8_t msg[15];
  for (int i = 0; i < 15; ++i) msg[i] = static_cast<std::uint8_t>(i);
  EXPECT_EQ(nodes::sipHash24(key, msg, 0), 0x726fdb47dd0e0e31ULL);
  EXPECT_EQ(nodes::sipHash24(key, msg, 15), 0xa129ca6149be45e5ULL);

  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "renderer");
  std::vector<ess_msgs::heartbeat_t> beats;
  bus.subscribe<ess_msgs::heartbeat_t>(msgs::kHeartbeat, [&](const ess_msgs::heartbeat_t& h) { beats.push_back(h); });
  ::setenv("ESS_HEARTBEAT_KEY", "000102030405060708090a0b0c0d0e0f", 1);
  nodes::Heartbeat a(bus, "renderer", 0.0), b(bus, "renderer", 0.0);
  ::unsetenv("ESS_HEARTBEAT_KEY");
  a.poll(0, "x");
  a.poll(0, "x");
  b.poll(0, "x");
  bus.drain();
  ASSERT_EQ(beats.size(), 3u);
  EXPECT_EQ(beats[0].version, 2);
  EXPECT_EQ(beats[0].pid, static_cast<std::int32_t>(::getpid()));
  EXPECT_EQ(beats[0].token, beats[1].token);
  EXPECT_NE(beats[0].token, beats[2].token) << "another start, another token";
  EXPECT_NE(beats[0].token, 0);
  for (const auto& h : beats) EXPECT_EQ(h.auth, nodes::heartbeatAuth(key, h));
  EXPECT_NE(beats[0].auth, beats[1].auth);
  // A forger replays the last heartbeat with the next seq: without the key its auth is wrong.
  auto forged = beats[1];
  ++forged.seq;
  EXPECT_NE(forged.auth, nodes::heartbeatAuth(key, forged));
  // Without ESS_HEARTBEAT_KEY: auth 0.
  nodes::Heartbeat c(bus, "renderer", 0.0);
  c.poll(0, "x");
  bus.drain();
  EXPECT_EQ(beats.back().auth, 0);
}

// --- 2: durations -----------------------------------------------------------------------------

TEST(HardeningDurationTest, AHugeCommandTimeoutCannotSwitchTheDeadManOff) {
  Rig rig;
  auto cfg = exactHusky();
  cfg.cmd_timeout_us = 500000;
  nodes::HuskySim husky(rig.bus, cfg, nodes::CollisionMap::box(-50, 50, -50, 50));
  rig.tick();
  ess_msgs::velocity_cmd_t c;
  c.version = c.kVersion;
  c.utime = 0;
  c.source = "forger";
  c.v_mps = 0.5;
  c.w_radps = 0.0;
  c.timeout_us = std::numeric_limits<std::int64_t>::max();
  publishRaw(rig.lcm, msgs::kCmdVel, c);
  rig.bus.drain();
  rig.tick(300);  // 3 s without another command
  EXPECT_EQ(husky.base().state().v_mps, 0.0) << "the base still drives";
  EXPECT_LT(husky.base().state().gt_pose.x(), 0.6);
}

TEST(HardeningDurationTest, EveryDurationFieldHasADocumentedMaximum) {
  ess_msgs::velocity_cmd_t c{};
  c.version = c.kVersion;
  c.timeout_us = 1'000'000;
  EXPECT_EQ(bridge::validate(c), "");
  c.timeout_us = 1'000'001;
  EXPECT_NE(bridge::validate(c), "");
  auto k = clockTick(0, 0);
  k.step_us = 60'000'000;
  EXPECT_EQ(bridge::validate(k), "");
  k.step_us = 60'000'001;
  EXPECT_NE(bridge::validate(k), "");
  ess_msgs::scan_progress_t p{};
  p.version = p.kVersion;
  p.num_sectors = 12;
  p.remaining_us = 3'600'000'000LL;
  EXPECT_EQ(bridge::validate(p), "");
  p.remaining_us = 3'600'000'001LL;
  EXPECT_NE(bridge::validate(p), "");
  ess_msgs::scan_done_t d{};
  d.version = d.kVersion;
  d.path = "/x.ply";
  d.sensor_orientation[0] = 1;
  d.duration_us = 3'600'000'000LL;
  EXPECT_EQ(bridge::validate(d), "");
  d.duration_us = 3'600'000'001LL;
  EXPECT_NE(bridge::validate(d), "");
  d.duration_us = -1;
  EXPECT_NE(bridge::validate(d), "");
}

// --- 3: exceptions in handlers ----------------------------------------------------------------

TEST(HardeningHandlerTest, AThrowingHandlerIsLoggedAndTheNextMessageHandled) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  std::vector<std::int64_t> handled;
  bus.subscribe<ess_msgs::sim_ack_t>(msgs::kSimAck, [&](const ess_msgs::sim_ack_t& a) {
    if (a.tick == 0) throw std::runtime_error("No space left on device");
    handled.push_back(a.tick);
  });
  for (std::int64_t i = 0; i < 2; ++i) {
    ess_msgs::sim_ack_t a;
    a.version = a.kVersion;
    a.utime = 0;
    a.tick = i;
    a.process = "x";
    bus.publish(msgs::kSimAck, a);
  }
  EXPECT_NO_THROW(bus.drain());
  EXPECT_EQ(handled, std::vector<std::int64_t>{1});
  EXPECT_EQ(bus.handlerErrors(), 1u);
}

TEST(HardeningHandlerTest, TheRendererGoesOnWhenTheMapPictureCannotBeWritten) {
  nodes::RendererConfig cfg;
  cfg.map_period_us = 200000;
  int attempts = 0;
  RendererRig rig(cfg, [&](std::int64_t, const Eigen::Isometry3d&) {
    ++attempts;
    throw std::runtime_error("map.png: No space left on device");
  });
  EXPECT_NO_THROW(rig.tick(101));
  EXPECT_EQ(rig.renderer.scans(), 10u);
  EXPECT_EQ(attempts, 5);
  EXPECT_EQ(rig.renderer.mapFailures(), 5u);
}

// --- 11: a bad request is answered ------------------------------------------------------------

TEST(HardeningLeicaTest, AnUnsafeNameIsAnsweredWithBadRequest) {
  LeicaRig rig(nullptr, 0.5);
  rig.tick(3);
  publishRaw(rig.lcm, msgs::kScanRequest, test::scanRequest(4, "../evil"));
  rig.bus.drain();
  ASSERT_EQ(rig.failed.size(), 1u);
  EXPECT_EQ(rig.failed[0].request_id, 4);
  EXPECT_EQ(rig.failed[0].code, +ess_msgs::scan_failed_t::BAD_REQUEST);
  EXPECT_NE(rig.failed[0].reason.find("../evil"), std::string::npos) << rig.failed[0].reason;
  EXPECT_FALSE(rig.leica.busy());
  // Control bytes of the name do not reach the reply (nor the logs) raw (an LCM string ends at NUL).
  publishRaw(rig.lcm, msgs::kScanRequest, test::scanRequest(5, "a\x1b[2J\x7f" "b"));
  rig.bus.drain();
  ASSERT_EQ(rig.failed.size(), 2u);
  EXPECT_EQ(rig.failed[1].code, +ess_msgs::scan_failed_t::BAD_REQUEST);
  EXPECT_EQ(rig.failed[1].reason.find('\x1b'), std::string::npos);
  EXPECT_NE(rig.failed[1].reason.find("a\\x1b[2J\\x7fb"), std::string::npos) << rig.failed[1].reason;
}

// --- 12: forged poses, empty scans -----------------------------------------------------------

TEST(HardeningLeicaTest, AForgedPoseOutsideTheHallIsNotUsed) {
  LeicaRig rig(nullptr, 0.5);
  rig.tick(3);
  bridge::PoseWithCov forged;
  forged.pose = bridge::fromPlanar(1000.0, 0.0, 0.0);
  rig.bus.publish(msgs::kGroundTruthPose, bridge::toLcm(forged));
  rig.bus.drain();
  publishRaw(rig.lcm, msgs::kScanRequest, test::scanRequest(7, ""));
  rig.bus.drain();
  rig.tick(60);
  ASSERT_EQ(rig.done.size(), 1u);
  EXPECT_GT(rig.done[0].num_points, 100);
  EXPECT_NEAR(rig.done[0].sensor_position[0], 0.0, 1e-6);
  EXPECT_EQ(rig.leica.posesRejected(), 1u);
}

TEST(HardeningRendererTest, AForgedPoseOutsideTheHallIsNotUsed) {
  nodes::RendererConfig cfg;
  cfg.workspace = nodes::hallWorkspace(test::smallHall().hall);
  RendererRig rig(cfg);
  std::vector<double> xs;
  rig.bus.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [&](const ess_msgs::lidar_scan_t& m) { xs.push_back(m.sensor_position[1]); });
  rig.tick(5);
  bridge::PoseWithCov forged;
  forged.pose = bridge::fromPlanar(1.0, -300.0, 0.0);
  for (int i = 0; i < 30; ++i) {
    rig.bus.publish(msgs::kGroundTruthPose, bridge::toLcm(forged));
    rig.tick();
  }
  ASSERT_GE(xs.size(), 3u);
  for (double y : xs) EXPECT_NEAR(y, 0.0, 1e-9);
  EXPECT_GE(rig.renderer.posesRejected(), 30u);
}

TEST(HardeningLeicaTest, AnEmptyScanIsAFailure) {
  struct Empty : nodes::ScanBackend {
    nodes::AcquiredScan acquire(const Eigen::Isometry3d&, std::uint64_t) override { return {}; }
    std::string name() const override { return "empty"; }
  } empty;
  LeicaRig rig(&empty, 0.5);
  rig.tick(3);
  publishRaw(rig.lcm, msgs::kScanRequest, test::scanRequest(8, "sp08"));
  rig.bus.drain();
  rig.tick(60);
  EXPECT_TRUE(rig.done.empty());
  ASSERT_EQ(rig.failed.size(), 1u);
  EXPECT_EQ(rig.failed[0].request_id, 8);
  EXPECT_EQ(rig.failed[0].code, +ess_msgs::scan_failed_t::SIM_FAILED);
  EXPECT_FALSE(std::filesystem::exists(rig.dir / "scans/sp08.pcd"));
}

// --- 16c: a respawned Husky resumes -----------------------------------------------------------

TEST(HardeningHuskyTest, ARespawnedHuskyResumesFromItsLastState) {
  test::TempDir dir;
  auto cfg = exactHusky();
  cfg.base.odometry_errors = true;
  cfg.state_file = dir / "husky.state";
  const auto map = nodes::CollisionMap::box(-50, 50, -50, 50);
  nodes::BaseState before;
  std::int64_t utime = 0;
  {
    Rig rig;
    nodes::HuskySim a(rig.bus, cfg, map);
    EXPECT_FALSE(a.resumed());
    rig.tick();
    for (int i = 0; i < 10; ++i) {
      bridge::VelocityCommand c;
      c.v_mps = 0.8;
      c.w_radps = 0.2;
      rig.bus.publish(msgs::kCmdVel, bridge::toLcm(c));
      rig.tick(20);
    }
    before = a.base().state();
    utime = a.time().nowUs();
    EXPECT_GT(before.gt_pose.x(), 1.0);
    // Killed now (no chance to write at the end): the file on disk is at most a tick of
    // state_sim_period_s behind, however little wall time passed (these 2 s took milliseconds;
    // written only every state_period_s of wall time, it said 0.01 s).
    std::smatch m;
    const std::string text = test::slurp(cfg.state_file);
    ASSERT_TRUE(std::regex_search(text, m, std::regex("utime ([0-9]+)")));
    EXPECT_GE(std::stoll(m[1]), utime - static_cast<std::int64_t>(cfg.state_sim_period_s * 1e6)) << text;
  }  // the process ends (or is killed after its last periodic write)
  Rig rig;
  nodes::HuskySim b(rig.bus, cfg, map);
  ASSERT_TRUE(b.resumed());
  EXPECT_EQ(b.resumeUtime(), utime);
  EXPECT_TRUE(b.base().state().gt_pose.isApprox(before.gt_pose, 1e-12));
  EXPECT_TRUE(b.base().state().odo_pose.isApprox(before.odo_pose, 1e-12));
  EXPECT_DOUBLE_EQ(b.base().state().left_m, before.left_m);
  EXPECT_DOUBLE_EQ(b.base().state().time_s, before.time_s);
  // Its clock goes on from there: the pose does not move without commands, the time does.
  nodes::SimClockConfig cc;
  cc.start_utime = b.resumeUtime();
  nodes::SimClock clock(rig.bus, cc);
  for (int i = 0; i < 5; ++i) {
    clock.publishTick();
    rig.bus.drain();
  }
  EXPECT_EQ(b.time().nowUs(), utime + 40000);
  EXPECT_TRUE(b.base().state().gt_pose.isApprox(before.gt_pose, 1e-9));
  // A state file of another run (another parent process) is not resumed from.
  test::writeText(cfg.state_file, std::regex_replace(test::slurp(cfg.state_file), std::regex("parent [0-9]+"), "parent 0"));
  Rig rig2;
  nodes::HuskySim c(rig2.bus, cfg, map);
  EXPECT_FALSE(c.resumed());
  EXPECT_EQ(c.resumeUtime(), 0);
  EXPECT_TRUE(c.base().state().gt_pose.isApprox(cfg.start_pose));
}

// --- 16: logs ---------------------------------------------------------------------------------

TEST(HardeningLogTest, ControlBytesAreEscapedInLogLines) {
  testing::internal::CaptureStderr();
  ess::log::warn("leica: request from ", std::string("ev\0il\x1b[31m\r\n", 12));
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "[warn] leica: request from ev\\x00il\\x1b[31m\\x0d\\x0a\n");
}
