// The processes' classes driven in-process over memq://: the Husky's kinematics against the
// closed form and its stop on collision, the Leica trigger's refusals and scans, the renderer,
// and the lockstep clock.
#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "rigs.hpp"

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_progress_t.hpp>
#include <ess_msgs/scan_request_t.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>

using namespace ess;

using test::exactHusky;
using test::Rig;

TEST(HuskyTest, StraightMatchesClosedForm) {
  Rig rig;
  nodes::HuskySim husky(rig.bus, exactHusky(), nodes::CollisionMap::box(-50, 50, -50, 50));
  rig.tick();
  rig.cmd(0.8, 0.0);
  rig.tick(300);  // 3 s at 10 ms
  // Ramp at 3 m/s^2 to 0.8 m/s (0.2667 s), then constant: x = v T - v^2 / (2 a).
  const double T = 3.0, v = 0.8, a = 3.0;
  const auto& s = husky.base().state();
  EXPECT_NEAR(s.gt_pose.x(), v * T - v * v / (2 * a), 0.01);
  EXPECT_NEAR(s.gt_pose.y(), 0.0, 1e-6);
  EXPECT_NEAR(s.v_mps, v, 1e-9);
}

TEST(HuskyTest, ArcMatchesClosedForm) {
  Rig rig;
  nodes::HuskySim husky(rig.bus, exactHusky(), nodes::CollisionMap::box(-50, 50, -50, 50));
  rig.tick();
  const double v = 0.5, w = 0.25, T = 4.0;  // radius 2 m
  rig.cmd(v, w);
  rig.tick(400);
  // v and w ramp together (constant curvature): arc length s = v T - v^2 / (2 a_eff), a_eff the
  // tighter of 3 m/s^2 and 6 rad/s^2 * v / w.
  const double a = std::min(3.0, 6.0 * v / w), sarc = v * T - v * v / (2 * a), R = v / w, th = sarc / R;
  const auto& s = husky.base().state();
  EXPECT_NEAR(s.gt_pose.x(), R * std::sin(th), 0.01);
  EXPECT_NEAR(s.gt_pose.y(), R * (1 - std::cos(th)), 0.01);
  EXPECT_NEAR(s.gt_pose.z(), th, 0.005);
}

TEST(HuskyTest, LimitsAndCommandTimeout) {
  Rig rig;
  auto cfg = exactHusky();
  cfg.cmd_timeout_us = 600'000;
  nodes::HuskySim husky(rig.bus, cfg, nodes::CollisionMap::box(-50, 50, -50, 50));
  rig.tick();
  rig.cmd(5.0, 0.0);  // above the 1 m/s limit
  rig.tick(50);
  EXPECT_NEAR(husky.base().state().v_mps, 1.0, 1e-9);
  rig.tick(50);  // no command for 1 s > 0.6 s: decelerates to a stop (1/3 s)
  EXPECT_NEAR(husky.base().state().v_mps, 0.0, 1e-9);
}

TEST(HuskyTest, StopsAndReportsOnCollision) {
  Rig rig;
  const auto scene = test::smallHall();
  nodes::HuskySim husky(rig.bus, exactHusky(), nodes::CollisionMap::fromScene(scene));
  std::optional<ess_msgs::controller_state_t> state;
  rig.bus.subscribe<ess_msgs::controller_state_t>(msgs::kBaseState, [&](const ess_msgs::controller_state_t& m) { state = m; });
  rig.tick();
  rig.cmd(1.0, 0.0);
  rig.tick(600);  // would reach x = 6 m; the box starts at x = 3
  const auto& s = husky.base().state();
  EXPECT_TRUE(s.collided);
  EXPECT_EQ(s.collision, "box");
  EXPECT_LT(s.gt_pose.x(), 3.0 - 0.45 + 1e-6);
  EXPECT_GT(s.gt_pose.x(), 3.0 - 0.45 - 0.02);
  EXPECT_EQ(s.v_mps, 0.0);
  ASSERT_TRUE(state);
  EXPECT_TRUE(state->collided);
  EXPECT_NE(state->detail.find("box"), std::string::npos);
  EXPECT_EQ(husky.collisions(), 1u);
  // Backing away clears it.
  rig.cmd(-0.5, 0.0);
  rig.tick(100);
  EXPECT_FALSE(husky.base().state().collided);
  EXPECT_LT(husky.base().state().gt_pose.x(), 2.2);
}

TEST(HuskyTest, TheBaseCollidesAsItsRectangle) {
  // A box whose edge is 0.45 m beside the base's centre: the Husky's 0.67 m wide rectangle passes
  // along it, the 0.6 m disc (its half-diagonal) would not; turned across, the rectangle hits it.
  auto m = nodes::CollisionMap::box(-10, 10, -10, 10);
  m.addPolygon({{-2, 0.45}, {2, 0.45}, {2, 1.5}, {-2, 1.5}}, "box");
  EXPECT_EQ(m.collision(Eigen::Vector3d(0, 0, 0), 0.99, 0.67), "");
  EXPECT_EQ(m.collision(Eigen::Vector2d(0, 0), 0.6), "box");
  EXPECT_EQ(m.collision(Eigen::Vector3d(0, 0, M_PI / 2), 0.99, 0.67), "box");
  EXPECT_EQ(m.collision(Eigen::Vector3d(9.6, 0, 0), 0.99, 0.67), "wall");
  // The simulated base with [robot]'s rectangle drives along the box.
  nodes::DiffDriveConfig c;
  c.odometry_errors = false;
  c.robot_length_m = 0.99;
  c.robot_width_m = 0.67;
  nodes::DiffDriveBase b(c, m, Eigen::Vector3d(-1.5, 0, 0));
  b.command(0.5, 0.0);
  for (int i = 0; i < 400; ++i) b.step(0.01);
  EXPECT_FALSE(b.state().collided) << b.state().collision;
  EXPECT_GT(b.state().gt_pose.x(), 0.3);
}

// The fault "block" (issue #16): the box appears in the husky's collision map at its simulated time
// (not before: the base drives through where it will be), and the base stops at it.
TEST(HuskyTest, TheObstacleOfAFaultBlockStopsTheBaseFromItsTime) {
  const auto drive = [](const std::string& faults) {
    Rig rig;
    if (!faults.empty()) rig.bus.setFaults(nodes::parseFaults("[faults]\n" + faults + "\n", "t.ini"));
    nodes::HuskySim husky(rig.bus, exactHusky(), nodes::CollisionMap::box(-50, 50, -50, 50));
    rig.tick();
    rig.cmd(1.0, 0.0);
    rig.tick(400);  // 4 s at 10 ms
    return std::make_pair(husky.base().state(), husky.collisions());
  };
  const auto [free, free_hits] = drive("");
  EXPECT_GT(free.gt_pose.x(), 3.0);
  EXPECT_EQ(free_hits, 0u);
  const auto [later, later_hits] = drive("block = 1:0:0.5:5");  // after the drive: passed through
  EXPECT_GT(later.gt_pose.x(), 3.0);
  EXPECT_EQ(later_hits, 0u);
  const auto [blocked, hits] = drive("block = 2.5:0:0.5:0.5");
  EXPECT_EQ(hits, 1u);
  EXPECT_TRUE(blocked.collided);
  EXPECT_EQ(blocked.collision, "obstacle 1 (fault block)");
  EXPECT_LT(blocked.gt_pose.x(), 2.25);
}

TEST(HuskyTest, OdometryDriftsButIsSeeded) {
  auto run = [](std::uint64_t seed) {
    Rig rig;
    auto cfg = exactHusky();
    cfg.base.odometry_errors = true;
    cfg.base.seed = seed;
    nodes::HuskySim husky(rig.bus, cfg, nodes::CollisionMap::box(-50, 50, -50, 50));
    rig.tick();
    rig.cmd(1.0, 0.1);
    rig.tick(500);
    return std::make_pair(husky.base().state().gt_pose, husky.base().state().odo_pose);
  };
  const auto a = run(3), b = run(3);
  EXPECT_TRUE(a.second.isApprox(b.second, 1e-12));
  EXPECT_GT((a.first - a.second).head<2>().norm(), 1e-4);  // drift
  EXPECT_LT((a.first - a.second).head<2>().norm(), 0.5);
}

TEST(HuskyTest, SlipMakesTheOdometryDriftMoreAndLeavesTheTruth) {
  // A drive with hard accelerations and turns: stop-and-go along a zig-zag.
  auto run = [](bool slip) {
    Rig rig;
    auto cfg = exactHusky();
    cfg.base.odometry_errors = true;
    cfg.base.slip = slip;
    cfg.base.slip_rate_hz = 2.0;
    cfg.base.seed = 7;
    nodes::HuskySim husky(rig.bus, cfg, nodes::CollisionMap::box(-50, 50, -50, 50));
    rig.tick();
    double worst = 0;
    for (int leg = 0; leg < 8; ++leg) {
      rig.cmd(1.0, leg % 2 ? 0.8 : -0.8);
      rig.tick(150);
      rig.cmd(0.0, 0.0);
      rig.tick(60);
      const auto& s = husky.base().state();
      worst = std::max(worst, (s.gt_pose - s.odo_pose).head<2>().norm());
    }
    const auto& s = husky.base().state();
    return std::make_tuple(s.gt_pose, worst, s.slip_events);
  };
  const auto [gt_off, err_off, ev_off] = run(false);
  const auto [gt_on, err_on, ev_on] = run(true);
  std::printf("odometry error (max over the legs): %.3f m with %ld slip events, %.3f m without slip\n", err_on, ev_on, err_off);
  EXPECT_EQ(ev_off, 0);
  EXPECT_GT(ev_on, 3);
  EXPECT_TRUE(gt_on.isApprox(gt_off, 1e-12)) << gt_on.transpose() << " vs " << gt_off.transpose();  // the truth does not slip
  EXPECT_GT(err_on, 2.0 * err_off) << "odometry error with slip " << err_on << " m, without " << err_off << " m";
  // Seeded: the same events again.
  EXPECT_EQ(std::get<2>(run(true)), ev_on);
}

using test::LeicaRig;

TEST(LeicaTest, ScansAfterTheDurationAndWritesPoseAndChecksum) {
  LeicaRig rig;
  rig.tick(5);
  rig.request(7);
  EXPECT_TRUE(rig.leica.busy());
  rig.tick(150);  // 1.5 s < 2 s
  EXPECT_TRUE(rig.done.empty());
  EXPECT_FALSE(std::filesystem::exists(rig.dir / "scans/scan_7.pcd"));
  rig.tick(60);
  ASSERT_EQ(rig.done.size(), 1u);
  const auto& d = rig.done[0];
  EXPECT_EQ(d.request_id, 7);
  EXPECT_EQ(d.duration_us, 2'000'000);
  ASSERT_TRUE(std::filesystem::exists(d.path));
  const auto scan = io::readScan(d.path);
  EXPECT_EQ(static_cast<std::int64_t>(scan.returns()), d.num_points);
  EXPECT_GT(d.num_points, 1000);
  EXPECT_EQ(bridge::scanChecksum(scan), d.checksum);
  EXPECT_EQ(scan.meta.at("checksum"), d.checksum);
  // The pose it was given (the ground truth of GROUND_TRUTH_POSE until localization): flagged.
  EXPECT_EQ(scan.pose_kind, io::PoseKind::GroundTruth);
  EXPECT_NEAR(scan.pose.translation().z(), 1.0, 1e-9);
  // Points in the scanner frame, the truth (pose, labels) beside the scan.
  const auto truth = io::readScanTruth(io::truthPathOf(d.path));
  EXPECT_TRUE(truth.pose.isApprox(scan.pose, 1e-9));
  ASSERT_EQ(truth.labels.size(), scan.points.size());
  for (std::size_t i = 0; i < scan.points.size(); ++i) ASSERT_EQ(scan.hasReturn(i), truth.labels[i] != io::kNoReturnLabel) << i;
  // Progress: accepted, 11 sector steps, writing.
  ASSERT_GE(rig.progress.size(), 12u);
  EXPECT_EQ(rig.progress.front().state, +ess_msgs::scan_progress_t::STATE_ACCEPTED);
  EXPECT_EQ(rig.progress.back().state, +ess_msgs::scan_progress_t::STATE_WRITING);
  EXPECT_EQ(rig.progress.back().sector, 12);
  EXPECT_FALSE(rig.leica.busy());
}

TEST(LeicaTest, RefusesWhileScanningMovingOrWithoutPose) {
  LeicaRig rig;
  rig.request(1);  // no clock, no pose yet
  ASSERT_EQ(rig.failed.size(), 1u);
  EXPECT_EQ(rig.failed[0].code, +ess_msgs::scan_failed_t::NO_POSE);
  rig.tick(3);
  rig.request(2);
  rig.request(3);  // busy
  ASSERT_EQ(rig.failed.size(), 2u);
  EXPECT_EQ(rig.failed[1].code, +ess_msgs::scan_failed_t::BUSY);
  EXPECT_NE(rig.failed[1].reason.find("already scanning"), std::string::npos);
  rig.tick(210);
  ASSERT_EQ(rig.done.size(), 1u);
  {
    // Published raw (Bus::publish validates): rejected at decode, answered.
    test::publishRaw(rig.lcm, msgs::kScanRequest, test::scanRequest(4, "../../etc/x"));
    rig.bus.drain();
    EXPECT_GE(rig.bus.rejected(), 1u);
    ASSERT_EQ(rig.failed.size(), 3u);
    EXPECT_EQ(rig.failed[2].request_id, 4);
    EXPECT_EQ(rig.failed[2].code, +ess_msgs::scan_failed_t::BAD_REQUEST);
  }
  // Asked again for a scan on disk (its SCAN_DONE was lost, or the node restarted): announced
  // again under the new request, the same file and checksum, never scanned twice.
  rig.request(6, "scan_2");
  ASSERT_EQ(rig.done.size(), 2u);
  EXPECT_EQ(rig.done[1].request_id, 6);
  EXPECT_EQ(rig.done[1].path, rig.done[0].path);
  EXPECT_EQ(rig.done[1].checksum, rig.done[0].checksum);
  EXPECT_EQ(rig.done[1].num_points, rig.done[0].num_points);
  EXPECT_EQ(rig.leica.reannounced(), 1u);
  EXPECT_EQ(rig.failed.size(), 3u);
  // A file there that is not a scan: refused.
  test::writeText(rig.dir / "scans/other.pcd", "not a scan");
  rig.request(7, "other");
  ASSERT_EQ(rig.failed.size(), 4u);
  EXPECT_EQ(rig.failed[3].code, +ess_msgs::scan_failed_t::BAD_REQUEST);
  EXPECT_NE(rig.failed[3].reason.find("exists already and is not a scan"), std::string::npos) << rig.failed[3].reason;
  // Moving.
  rig.cmd(0.5, 0.0);
  rig.tick(30);
  rig.request(5);
  ASSERT_EQ(rig.failed.size(), 5u);
  EXPECT_EQ(rig.failed[4].code, +ess_msgs::scan_failed_t::MOVING);
}

TEST(LeicaTest, MovingDuringTheScanFailsIt) {
  LeicaRig rig;
  rig.tick(3);
  rig.request(9);
  rig.tick(20);
  rig.cmd(0.3, 0.0);
  rig.tick(20);
  ASSERT_EQ(rig.failed.size(), 1u);
  EXPECT_EQ(rig.failed[0].code, +ess_msgs::scan_failed_t::MOVING);
  EXPECT_FALSE(rig.leica.busy());
  rig.tick(300);
  EXPECT_TRUE(rig.done.empty());
  EXPECT_FALSE(std::filesystem::exists(rig.dir / "scans/scan_9.pcd"));
}

TEST(LeicaTest, WritesTheLocalizationPoseAndScansWhereTheScannerTrulyStands) {
  // The Husky stands at the origin (GROUND_TRUTH_POSE, the simulator's); the robot's estimate is
  // 5 cm and 0.5 degree off. The file gets the estimate, flagged estimated; the points are the
  // scan from where the scanner truly stands; the truth file has the true pose.
  Rig rig;
  const world::Scene scene = test::smallHall();
  const auto mesh = sim::MeshScene::fromScene(scene);
  test::TempDir dir;
  nodes::HuskySim husky(rig.bus, exactHusky(), nodes::CollisionMap::fromScene(scene));
  const auto spec = sim::ScanSpec::terrestrial(2.0);
  nodes::SimScanBackend backend(mesh, spec);
  nodes::SimTruthPose truth(rig.bus, 1.0);
  backend.simulateAt(&truth);
  nodes::LeicaConfig cfg;
  cfg.duration_s = 0.5;
  cfg.out_dir = dir / "scans";
  ASSERT_EQ(cfg.pose_source, nodes::LeicaPoseSource::Localization);  // the default
  nodes::LeicaNode leica(rig.bus, cfg, backend);
  std::vector<ess_msgs::scan_done_t> done;
  std::vector<ess_msgs::scan_failed_t> failed;
  rig.bus.subscribe<ess_msgs::scan_done_t>(msgs::kScanDone, [&](const ess_msgs::scan_done_t& m) { done.push_back(m); });
  rig.bus.subscribe<ess_msgs::scan_failed_t>(msgs::kScanFailed, [&](const ess_msgs::scan_failed_t& m) { failed.push_back(m); });
  rig.tick(3);
  // The simulator's pose is there, the robot's estimate is not: no pose.
  rig.bus.publish(msgs::kScanRequest, test::scanRequest(1, "", rig.clock.nowUs()));
  rig.bus.drain();
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].code, +ess_msgs::scan_failed_t::NO_POSE);
  bridge::PoseWithCov est;
  est.utime = rig.clock.nowUs();
  est.pose = bridge::fromPlanar(0.05, -0.03, 0.5 * M_PI / 180);
  rig.bus.publish(msgs::kLocalizationPose, bridge::toLcm(est));
  rig.bus.drain();
  rig.bus.publish(msgs::kScanRequest, test::scanRequest(2, "", rig.clock.nowUs()));
  rig.bus.drain();
  rig.tick(60);
  ASSERT_EQ(done.size(), 1u) << (failed.size() > 1 ? failed.back().reason : "");
  const auto scan = io::readScan(done[0].path);
  EXPECT_EQ(scan.pose_kind, io::PoseKind::Estimated);
  const Eigen::Isometry3d want = est.pose * Eigen::Translation3d(0, 0, 1.0);
  EXPECT_TRUE(scan.pose.isApprox(want, 1e-9)) << scan.pose.matrix();
  const auto t = io::readScanTruth(io::truthPathOf(done[0].path));
  EXPECT_TRUE(t.pose.isApprox(Eigen::Isometry3d(Eigen::Translation3d(0, 0, 1.0)), 1e-9)) << t.pose.matrix();
  // The points: the scan simulated at the true pose with the request's seed, not at the estimate.
  nodes::SimScanBackend plain(mesh, spec);
  const auto at_truth = plain.acquire(t.pose, cfg.seed + 2);
  const auto at_estimate = plain.acquire(want, cfg.seed + 2);
  ASSERT_EQ(at_truth.scan.points.size(), scan.points.size());
  std::size_t same_truth = 0, same_est = 0;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    if (!scan.hasReturn(i)) continue;
    same_truth += (scan.points[i] - at_truth.scan.points[i]).norm() < 1e-4;
    same_est += at_estimate.scan.hasReturn(i) && (scan.points[i] - at_estimate.scan.points[i]).norm() < 1e-4;
  }
  EXPECT_EQ(same_truth, scan.returns());
  // At the estimate the floor, the roof and the walls along x give the same ranges; the rest not.
  EXPECT_GT(scan.returns() - same_est, scan.returns() / 10) << same_est << " of " << scan.returns();
}

TEST(RendererTest, PublishesLidarAtTenHertzOfSimTime) {
  Rig rig;
  const auto scene = test::smallHall();
  const auto mesh = sim::MeshScene::fromScene(scene);
  nodes::HuskySim husky(rig.bus, exactHusky(), nodes::CollisionMap::fromScene(scene));
  sensors::EmbreeLidar lidar(mesh, sim::ScanSpec::lidar(2.0, 2.0), false, 1);
  nodes::RendererNode renderer(rig.bus, nodes::RendererConfig{}, lidar);
  std::vector<bridge::RangeImage> got;
  rig.bus.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [&](const ess_msgs::lidar_scan_t& m) {
    auto r = bridge::fromLcm(m);
    ASSERT_TRUE(r) << r.error;
    got.push_back(*r);
  });
  rig.tick(101);  // 1.0 s at 10 ms; the first tick brings the pose, scans at 0.01, 0.11, ..., 0.91 s
  EXPECT_EQ(got.size(), 10u);
  ASSERT_FALSE(got.empty());
  const auto& r = got.back();
  EXPECT_EQ(r.cols, 180);
  // The horizontal beam toward +x (azimuth 0) hits the box face at x = 3 from the origin.
  const int row0 = static_cast<int>(std::min_element(r.elevation_rad.begin(), r.elevation_rad.end(),
                                                     [](float a, float b) { return std::abs(a) < std::abs(b); }) -
                                    r.elevation_rad.begin());
  const int col0 = r.cols / 2;  // azimuth0 = -pi
  EXPECT_NEAR(r.range_m[static_cast<std::size_t>(row0) * r.cols + col0], 3.0, 0.002);
  EXPECT_NEAR(r.sensor_pose_world.translation().z(), 0.8, 1e-9);
}

TEST(RendererTest, AScanCarriesTheTimeOfThePoseItIsRenderedAt) {
  // In lockstep the husky's GROUND_TRUTH_POSE of a tick can arrive after the tick: the scan then
  // shows the scene at the previous pose and must carry that pose's time, not the tick's.
  Rig rig;
  const auto scene = test::smallHall();
  const auto mesh = sim::MeshScene::fromScene(scene);
  sensors::EmbreeLidar lidar(mesh, sim::ScanSpec::lidar(2.0, 2.0), false, 1);
  nodes::RendererNode renderer(rig.bus, nodes::RendererConfig{}, lidar);
  std::vector<bridge::RangeImage> got;
  rig.bus.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [&](const ess_msgs::lidar_scan_t& m) { got.push_back(*bridge::fromLcm(m)); });
  rig.tick(5);  // the clock at 50 ms, no pose yet: nothing rendered
  EXPECT_TRUE(got.empty());
  bridge::PoseWithCov p;
  p.utime = rig.clock.nowUs() - 10000;  // the pose of the tick before
  p.pose = bridge::fromPlanar(1.0, 0.5, 0.0);
  rig.bus.publish(msgs::kGroundTruthPose, bridge::toLcm(p));
  rig.bus.drain();
  rig.tick();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].utime, p.utime) << "the tick's time is " << rig.clock.nowUs();
  EXPECT_NEAR(got[0].sensor_pose_world.translation().x(), 1.0, 1e-9);
}

TEST(SimClockTest, LockstepWaitsForEveryParticipant) {
  Rig rig;
  nodes::SimClockConfig c;
  c.lockstep = true;
  c.participants = {"a", "b"};
  nodes::SimClock clock(rig.bus, c);
  lcm::LCM other("memq://");  // not connected: memq is per LCM instance
  nodes::Bus a(rig.lcm, "a"), b(rig.lcm, "b");
  int ta = 0, tb = 0;
  nodes::SimTime sa(a, [&](std::int64_t, std::int64_t) { ++ta; });
  clock.publishTick();
  rig.bus.drain();
  EXPECT_EQ(ta, 1);
  EXPECT_FALSE(clock.acked());  // b is missing
  nodes::SimTime sb(b, [&](std::int64_t, std::int64_t) { ++tb; });
  clock.publishTick();
  rig.bus.drain();
  EXPECT_TRUE(clock.acked());
  EXPECT_EQ(tb, 1);
  EXPECT_EQ(sa.nowUs(), 10000);
}

TEST(SimClockTest, RateAndAsFastAsPossible) {
  for (double rate : {10.0, 0.0}) {
    lcm::LCM lcm("memq://");
    nodes::Bus bus(lcm, "clock");
    nodes::SimClockConfig c;
    c.rate = rate;
    c.step_us = 10000;
    nodes::SimClock clock(bus, c);
    std::int64_t last = -1;
    int ticks = 0;
    nodes::SimTime t(bus, [&](std::int64_t u, std::int64_t) {
      last = u;
      ++ticks;
    });
    const auto t0 = std::chrono::steady_clock::now();
    clock.run([] { return true; }, 500000);  // until 0.5 s of simulated time
    bus.drain();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(ticks, 51) << "rate " << rate;
    EXPECT_EQ(last, 500000);
    if (rate > 0) {
      EXPECT_GT(wall, 0.045);  // 0.5 s at 10x: 50 ms of wall time
      EXPECT_LT(wall, 1.0);
    } else {
      EXPECT_LT(wall, 0.5);
    }
  }
}
