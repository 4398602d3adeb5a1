// ess-planner's node (issue #15 item 1) in-process over memq://: the reply protocol (retries, an
// unreachable SP skipped and reported, DONE at the end); a sweep placed at the localization pose,
// never at its sensor_position; the whole mission in the cell world (the simulated Husky, the
// Embree LiDAR, ess-slam's node, ess-nav, ess-controller, the Leica trigger and the planner) flown
// to END OF EXPERIMENT at the start; and that mission's planner inputs replayed with the ground
// truth replaced by garbage giving the same SPs (the planner never reads it; same inputs, same
// SPs).
#include "nav_rig.hpp"

#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/nodes/controller.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/nodes/planner.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pk_plan.hpp"
#include "ess/world/voxel_grid.hpp"

#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/next_sp_reply_t.hpp>
#include <ess_msgs/next_sp_request_t.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <numeric>

using namespace ess;
using M = navigation::MissionState;
using Reply = ess_msgs::next_sp_reply_t;
using MS = ess_msgs::mission_state_t;

namespace {

const std::string kCell = std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell";
constexpr double kLidarHeight = 0.8;

/// params/ess.ini's mission, coarse (Ang comb 2, the terrestrial scanner at 1 deg), a few scans.
mission::MissionConfig quickMission(int total_scans, int pk_sps) {
  auto o = pipeline::readEssParams(std::string(ESS_SOURCE_DIR) + "/params/ess.ini").offline();
  sim::applyAngComb(o.sensors, 2);
  o.sensors.terrestrial.h_res_deg = o.sensors.terrestrial.v_res_deg = 1.0;
  o.sensors.robot.lidar_height_m = kLidarHeight;
  o.mission.total_scans = total_scans;
  o.mission.pk_sps = pk_sps;
  return pipeline::missionConfigOf(o, pipeline::offlineScanners(o));
}

nodes::PlannerConfig plannerConfig() {
  nodes::PlannerConfig c;
  c.base_T_lidar.translation() = Eigen::Vector3d(0, 0, kLidarHeight);
  return c;
}

/// Voxels of `state` whose centres lie in the box [lo, hi].
std::size_t statesIn(const raycast::StateGrid& g, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, raycast::VoxelState state) {
  const auto& geo = g.geometry();
  std::size_t n = 0;
  const Eigen::Vector3i a = geo.voxelOf(lo).cwiseMax(0), b = geo.voxelOf(hi).cwiseMin(geo.size - Eigen::Vector3i::Ones());
  for (int z = a.z(); z <= b.z(); ++z)
    for (int y = a.y(); y <= b.y(); ++y)
      for (int x = a.x(); x <= b.x(); ++x) {
        const Eigen::Vector3d c = geo.center({x, y, z});
        if ((c.array() >= lo.array()).all() && (c.array() <= hi.array()).all() && g.at({x, y, z}) == state) ++n;
      }
  return n;
}

raycast::StateGrid voxelPrior(const world::Scene& scene) {
  const auto geo = world::GridGeometry::covering(scene.bounds(), 0.1);
  world::VoxelGrid g(geo);
  world::voxelizeSurface(scene.combinedMesh(), g);
  return raycast::StateGrid::fromVoxelGrid(g, raycast::VoxelState::Free);
}

/// The planner alone on a bus, fed as the controller, the localization and the LiDAR would.
struct Bench {
  lcm::LCM lcm{"memq://"};
  nodes::Bus bus{lcm, "test"};
  world::Scene scene = test::smallHall();
  sim::MeshScene mesh = sim::MeshScene::fromScene(scene);
  sensors::EmbreeLidar lidar{mesh, sim::ScanSpec::lidar(1.0, 1.0), false, 1};
  std::vector<Reply> replies;
  std::int64_t t_us = 0;
  Bench() {
    bus.subscribe<Reply>(msgs::kNextSpReply, [this](const Reply& m) { replies.push_back(m); });
  }
  /// The robot's pose (localization) and a sweep from there, 0.1 s later each.
  void at(const Eigen::Vector2d& xy, double yaw = 0) {
    t_us += 100000;
    bridge::PoseWithCov p;
    p.utime = t_us;
    p.pose = bridge::fromPlanar(xy.x(), xy.y(), yaw);
    sensors::RangeImage r;
    lidar.render(p.pose * Eigen::Translation3d(0, 0, kLidarHeight), r);
    r.utime = t_us;
    bus.publish(msgs::kLidarScan, bridge::toLcm(r));
    bus.publish(msgs::kLocalizationPose, bridge::toLcm(p));
    bus.drain();
  }
  /// Driven from `a` to `b` (poses and sweeps every 0.25 m).
  void drive(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const int n = std::max(1, static_cast<int>((b - a).norm() / 0.25));
    const double yaw = std::atan2(b.y() - a.y(), b.x() - a.x());
    for (int k = 1; k <= n; ++k) at(a + (b - a) * (static_cast<double>(k) / n), yaw);
  }
  void state(std::int8_t s, int sps_done, const std::string& cause = "test") {
    MS m;
    m.version = m.kVersion;
    m.utime = t_us;
    m.state = s;
    m.previous = s;
    m.cause = cause;
    m.sps_done = sps_done;
    m.has_target = false;
    m.target_x_m = m.target_y_m = 0;
    m.paused = false;
    bus.publish(msgs::kMissionState, m);
    bus.drain();
  }
  const Reply& request(std::int64_t id, const std::string& last_result, const Eigen::Vector2d& xy, int sps_done) {
    ess_msgs::next_sp_request_t r;
    r.version = r.kVersion;
    r.utime = t_us;
    r.request_id = id;
    r.x_m = xy.x();
    r.y_m = xy.y();
    r.sps_done = sps_done;
    r.last_result = last_result;
    bus.publish(msgs::kNextSpRequest, r);
    bus.drain();
    EXPECT_FALSE(replies.empty());
    return replies.back();
  }
  void navGoal(const Reply& r) {
    ess_msgs::nav_goal_t g;
    g.version = g.kVersion;
    g.utime = t_us;
    g.goal_id = 1000 + r.request_id;
    g.x_m = r.x_m;
    g.y_m = r.y_m;
    g.yaw_rad = 0;
    g.use_yaw = false;
    g.tolerance_m = 0.3;
    bus.publish(msgs::kNavGoal, g);
    bus.drain();
  }
};

}  // namespace

TEST(PlannerNodeTest, RepliesRetriesSkipsAnUnreachableSpAndEndsWithDone) {
  Bench b;
  test::TempDir dir;
  const auto prior = voxelPrior(b.scene);
  const Eigen::Vector2d start(-3.5, -2.5);
  nodes::PlannerNode planner(b.bus, plannerConfig(), prior, start, quickMission(3, 2), dir / "run");
  for (const auto& c : nodes::PlannerNode::channels()) EXPECT_NE(c, msgs::kGroundTruthPose);
  b.at(start);
  b.state(MS::SCANNING, 0, "start (the start is an SP)");
  b.at(start);  // the sweep at the SP: the scan is done in the core, the next SP chosen at once
  ASSERT_EQ(planner.core().scans().size(), 1u);
  EXPECT_EQ(planner.counters().lidar_at_sps, 1);
  const Reply first = b.request(5, "scanned", start, 1);
  EXPECT_EQ(planner.counters().precomputed, 1);  // ready before the request came
  ASSERT_EQ(first.status, +Reply::GO) << first.reason;
  EXPECT_EQ(first.request_id, 5);
  const Eigen::Vector2d sp2(first.x_m, first.y_m);
  // The same request again, and again under a new id before the controller acted: the same SP.
  const Reply again = b.request(5, "scanned", start, 1);
  EXPECT_EQ(again.request_id, 5);
  EXPECT_EQ(Eigen::Vector2d(again.x_m, again.y_m), sp2);
  const Reply retry = b.request(6, "scanned", start, 1);
  EXPECT_EQ(retry.request_id, 6);
  EXPECT_EQ(Eigen::Vector2d(retry.x_m, retry.y_m), sp2);
  EXPECT_EQ(planner.core().scans().size(), 1u);
  EXPECT_EQ(planner.counters().repeated, 2);
  // The controller drives there; the navigation refuses: the SP is skipped with the reason.
  b.navGoal(retry);
  const std::string why = "the goal was refused: unreachable (no path to the goal)";
  Reply r = b.request(7, why, start, 1);
  ASSERT_EQ(planner.core().skipped().size(), 1u);
  EXPECT_EQ(planner.core().skipped()[0].reason, why);
  EXPECT_EQ(planner.core().skipped()[0].sp.xy, sp2);
  // On to the end: every GO flown and scanned, until DONE.
  Eigen::Vector2d here = start;
  std::int64_t id = 8;
  int sps_done = 1;
  for (int leg = 0; leg < 6 && r.status == Reply::GO; ++leg) {
    const Eigen::Vector2d go(r.x_m, r.y_m);
    EXPECT_GT((go - sp2).norm(), 1e-6) << "the skipped SP was chosen again";
    b.navGoal(r);
    b.state(MS::MOVING, sps_done);
    // The first leg ends 1.2 m short (the controller's reaching timeout): scanned where it stands, noted.
    const Eigen::Vector2d stop = leg == 0 ? Eigen::Vector2d(go + (here - go).normalized() * 1.2) : go;
    b.drive(here, stop);
    here = stop;
    b.state(MS::SCANNING, sps_done, leg == 0 ? "reaching timeout: scanning where it stands" : "reached");
    b.at(here);
    ++sps_done;
    r = b.request(id++, "scanned", here, sps_done);
  }
  ASSERT_EQ(r.status, +Reply::DONE);
  EXPECT_FALSE(r.reason.empty());
  EXPECT_EQ(planner.core().scans().size(), 3u) << r.reason;  // total_scans
  b.state(MS::END_OF_EXPERIMENT, sps_done, "planner done: " + r.reason + ": target = start");
  b.drive(here, start);
  b.state(MS::IDLE, sps_done, "reached (at the start)");
  EXPECT_TRUE(planner.finished());
  EXPECT_EQ(planner.core().phase(), mission::MissionPhase::Done);
  // The outputs: sps.csv with statuses and reasons, planner.json, the picture.
  const auto rows = io::readSpsCsv(dir / "run/sps.csv");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].status, "scanned");
  EXPECT_EQ(rows[1].status, "skipped");
  EXPECT_EQ(rows[1].reason, why);
  EXPECT_EQ(rows[2].status, "scanned");
  EXPECT_EQ(rows[2].reason, "scanned 1.20 m from the SP (reaching timeout: scanning where it stands)");
  EXPECT_TRUE(rows[3].reason.empty()) << rows[3].reason;
  const Json j = Json::parse(io::readFile(dir / "run/planner.json"));
  EXPECT_TRUE(j.at("finished").get<bool>());
  EXPECT_EQ(j.at("scans").get<int>(), 3);
  ASSERT_EQ(j.at("skipped_sps").size(), 1u);
  EXPECT_EQ(j.at("skipped_sps")[0].at("reason").get<std::string>(), why);
  EXPECT_EQ(j.at("stop_reason").get<std::string>(), r.reason);
  EXPECT_GT(std::filesystem::file_size(dir / "run/sps.png"), 1000u);
  // A request after the end: DONE.
  EXPECT_EQ(b.request(id, "scanned", start, sps_done).status, +Reply::DONE);
}

namespace {

// A short mission flown by hand on the Bench: the start scan, then every GO driven to and scanned
// until DONE. `respawn(step)` is asked at every step (after each sweep at an SP, after each reply,
// halfway along each leg); when it says so, the planner is destroyed (a SIGKILL has no goodbye)
// and a new one started on the same run directory.
struct QuickFlight {
  std::vector<Reply> replies;
  std::vector<Eigen::Vector2d> scans;
  std::string stop_reason;
  int respawns = 0, resumed = 0;
};
QuickFlight flyQuick(const std::string& run_dir, const std::function<bool(int)>& respawn = {}, bool drop_state = false) {
  Bench b;
  const auto prior = voxelPrior(b.scene);
  const Eigen::Vector2d start(-3.5, -2.5);
  auto cfg = plannerConfig();
  cfg.state_every_sweeps = 1;  // nothing integrated is lost: the respawned mission is the same
  const auto mission = quickMission(4, 2);
  // The planner's process has its own bus (destroyed with it), on the bench's memq:// LCM.
  auto pbus = std::make_unique<nodes::Bus>(b.lcm, "ess-planner");
  auto planner = std::make_unique<nodes::PlannerNode>(*pbus, cfg, prior, start, mission, run_dir);
  QuickFlight f;
  int step = 0;
  const auto maybeRespawn = [&] {
    if (!respawn || !respawn(step++)) return;
    planner.reset();
    pbus.reset();
    if (drop_state) std::filesystem::remove(run_dir + "/planner.state");
    pbus = std::make_unique<nodes::Bus>(b.lcm, "ess-planner");
    planner = std::make_unique<nodes::PlannerNode>(*pbus, cfg, prior, start, mission, run_dir);
    ++f.respawns;
    f.resumed += planner->resumed();
  };
  b.at(start);
  b.state(MS::SCANNING, 0, "start (the start is an SP)");
  b.at(start);
  maybeRespawn();
  Eigen::Vector2d here = start;
  std::int64_t id = 5;
  int sps_done = 1;
  Reply r = b.request(id++, "scanned", here, sps_done);
  f.replies.push_back(r);
  for (int leg = 0; leg < 8 && r.status == Reply::GO; ++leg) {
    maybeRespawn();
    const Eigen::Vector2d go(r.x_m, r.y_m);
    b.navGoal(r);
    b.state(MS::MOVING, sps_done);
    const Eigen::Vector2d mid = 0.5 * (here + go);
    b.drive(here, mid);
    maybeRespawn();
    b.drive(mid, go);
    here = go;
    b.state(MS::SCANNING, sps_done, "reached");
    b.at(here);
    maybeRespawn();
    ++sps_done;
    r = b.request(id++, "scanned", here, sps_done);
    f.replies.push_back(r);
  }
  b.state(MS::END_OF_EXPERIMENT, sps_done, "planner done: " + r.reason + ": target = start");
  b.drive(here, start);
  b.state(MS::IDLE, sps_done, "reached (at the start)");
  EXPECT_TRUE(planner->finished());
  for (const auto& s : planner->core().scans()) f.scans.push_back(s.xy);
  f.stop_reason = planner->stopReason();
  return f;
}

}  // namespace

// Issue #16 (the planner's state on disk): a planner killed and respawned at every step of a
// mission (with a reply ready, right after a reply, halfway along a leg) goes on from its
// planner.state and flies the mission of a planner never killed; respawned without its state it
// starts over from the prior and the mission differs.
TEST(PlannerNodeTest, ARespawnGoesOnFromPlannerStateAndFliesTheSameMission) {
  test::TempDir dir;
  const QuickFlight whole = flyQuick(dir / "whole");
  ASSERT_GE(whole.scans.size(), 4u);
  const QuickFlight killed = flyQuick(dir / "killed", [](int) { return true; });
  EXPECT_GT(killed.respawns, 8);
  EXPECT_EQ(killed.resumed, killed.respawns);
  ASSERT_EQ(killed.replies.size(), whole.replies.size());
  for (std::size_t k = 0; k < whole.replies.size(); ++k) {
    SCOPED_TRACE("reply " + std::to_string(k));
    EXPECT_EQ(killed.replies[k].status, whole.replies[k].status);
    EXPECT_EQ(killed.replies[k].x_m, whole.replies[k].x_m);
    EXPECT_EQ(killed.replies[k].y_m, whole.replies[k].y_m);
    EXPECT_EQ(killed.replies[k].reason, whole.replies[k].reason);
  }
  EXPECT_EQ(killed.scans, whole.scans);
  EXPECT_EQ(killed.stop_reason, whole.stop_reason);
  const auto rows_k = io::readSpsCsv(dir / "killed/sps.csv"), rows_w = io::readSpsCsv(dir / "whole/sps.csv");
  ASSERT_EQ(rows_k.size(), rows_w.size());
  for (std::size_t k = 0; k < rows_w.size(); ++k) {  // all but the decision times (the steady clock)
    EXPECT_EQ(rows_k[k].phase, rows_w[k].phase);
    EXPECT_EQ(rows_k[k].xy, rows_w[k].xy);
    EXPECT_EQ(rows_k[k].path_m, rows_w[k].path_m);
    EXPECT_EQ(rows_k[k].gain, rows_w[k].gain);
    EXPECT_EQ(rows_k[k].status, rows_w[k].status);
  }
  // Without its state, a respawn after the first SP plans from the prior again: another mission.
  const QuickFlight lost = flyQuick(dir / "lost", [](int step) { return step == 1; }, true);
  EXPECT_EQ(lost.respawns, 1);
  EXPECT_EQ(lost.resumed, 0);
  bool differs = lost.replies.size() != whole.replies.size();
  for (std::size_t k = 0; !differs && k < whole.replies.size(); ++k)
    differs = lost.replies[k].x_m != whole.replies[k].x_m || lost.replies[k].y_m != whole.replies[k].y_m;
  EXPECT_TRUE(differs);
}

// A planner.state of another launch, or a damaged one, is not used: the mission starts from the
// prior (logged), and the file is replaced by this run's.
TEST(PlannerNodeTest, AStateOfAnotherRunOrDamagedIsNotUsed) {
  test::TempDir dir;
  const std::string run = dir / "run";
  {
    const QuickFlight f = flyQuick(run);
    ASSERT_GE(f.scans.size(), 4u);
  }
  const std::string good = io::readFile(run + "/planner.state");
  Bench b;
  const auto prior = voxelPrior(b.scene);
  const auto mission = quickMission(4, 2);
  {
    nodes::PlannerNode p(b.bus, plannerConfig(), prior, {-3.5, -2.5}, mission, run);
    EXPECT_TRUE(p.resumed());
    EXPECT_TRUE(p.finished());
  }
  std::string damaged = good;
  damaged[damaged.size() / 2] ^= 1;
  io::writeFileAtomic(run + "/planner.state", damaged);
  {
    nodes::PlannerNode p(b.bus, plannerConfig(), prior, {-3.5, -2.5}, mission, run);
    EXPECT_FALSE(p.resumed());
    EXPECT_TRUE(p.core().scans().empty());
  }
  io::writeFileAtomic(run + "/planner.state", good);
  setenv("ESS_LAUNCH_ID", "another-launch", 1);
  {
    nodes::PlannerNode p(b.bus, plannerConfig(), prior, {-3.5, -2.5}, mission, run);
    EXPECT_FALSE(p.resumed());
  }
  unsetenv("ESS_LAUNCH_ID");
  // Another start: another mission's state.
  io::writeFileAtomic(run + "/planner.state", good);
  {
    nodes::PlannerNode p(b.bus, plannerConfig(), prior, {-3.0, -2.5}, mission, run);
    EXPECT_FALSE(p.resumed());
  }
}

TEST(PlannerNodeTest, ASweepIsPlacedAtTheInterpolatedLocalizationPoseNotAtItsSensorPosition) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  const auto scene = test::smallHall(false);
  const auto prior = voxelPrior(scene);
  auto mc = quickMission(3, 1);
  mc.strategy = mission::Strategy::EssWithoutPk;  // the first action: scan where it stands
  nodes::PlannerNode planner(bus, plannerConfig(), prior, {-2, 1}, mc);
  // Poses 0.2 s apart around the sweep's time: it is placed between them, at (-2, 1).
  bridge::PoseWithCov p0, p1;
  p0.utime = 1'900'000;
  p0.pose = bridge::fromPlanar(-2.1, 1, 0);
  p1.utime = 2'100'000;
  p1.pose = bridge::fromPlanar(-1.9, 1, 0);
  // A sweep whose sensor_position (the simulator's truth) says (+3, -3): a wall 1.55 m ahead.
  const sensors::RangeImage r = test::wallAheadScan(1.55f, 2'000'000);
  MS m;
  m.version = m.kVersion;
  m.utime = 1'900'000;
  m.state = MS::SCANNING;
  m.previous = MS::IDLE;
  m.sps_done = 0;
  m.has_target = m.paused = false;
  m.target_x_m = m.target_y_m = 0;
  bus.publish(msgs::kLocalizationPose, bridge::toLcm(p0));
  bus.publish(msgs::kMissionState, m);
  bus.publish(msgs::kLidarScan, bridge::toLcm(r));
  bus.drain();
  EXPECT_EQ(planner.counters().lidar_placed, 0);  // it waits for a pose at or after its time
  bus.publish(msgs::kLocalizationPose, bridge::toLcm(p1));
  bus.drain();
  EXPECT_EQ(planner.counters().lidar_placed, 1);
  EXPECT_EQ(planner.counters().lidar_at_sps, 1);
  ASSERT_EQ(planner.core().scans().size(), 1u);
  const auto& dyn = planner.core().dynamicModel();
  // 1.55 m ahead of the interpolated localization pose (x = -0.45, not -0.55 or -0.35 of the poses
  // around it): the wall; before it: free; where the truth would put the wall: nothing.
  EXPECT_GT(statesIn(dyn, {-0.5, 0.5, 0.5}, {-0.4, 1.5, 1.1}, raycast::VoxelState::Occupied), 5u);
  EXPECT_GT(statesIn(dyn, {-1.6, 0.9, 0.7}, {-0.9, 1.1, 0.9}, raycast::VoxelState::Free), 5u);
  EXPECT_EQ(statesIn(dyn, {4.0, -3.5, 0.5}, {5.0, -2.5, 1.5}, raycast::VoxelState::Occupied), 0u);
  EXPECT_EQ(statesIn(dyn, {-10, -10, -1}, {10, 10, 10}, raycast::VoxelState::Occupied),
            statesIn(dyn, {-0.5, 0.5, 0.5}, {-0.4, 1.5, 1.1}, raycast::VoxelState::Occupied));  // nowhere else
}

namespace {

struct Message {
  std::string channel;
  std::vector<std::uint8_t> data;
};

/// The mission in the cell world.
struct Flight {
  std::vector<Message> messages;  ///< every message on the bus, in order
  std::vector<Reply> replies;     ///< the planner's
  std::vector<nodes::PlannerSp> sps;
  std::vector<navigation::Transition> transitions;
  std::string seq;                ///< the transitions as text
  std::size_t contacts = 0, scans_written = 0;
  Eigen::Vector2d start{Eigen::Vector2d::Zero()}, end{Eigen::Vector2d::Zero()};
  double sim_s = 0, wall_s = 0, driven_m = 0, core_path_m = 0, max_loc_err_m = 0;
  std::vector<double> decisions;
  nodes::PlannerCounters counters;
  std::string stop_reason, run_dir;
  bool finished = false;
  M final_state = M::Idle;
};

test::TempDir& flightDir() {
  static test::TempDir d;
  return d;
}

const mission::MissionConfig& cellMission() {
  static const mission::MissionConfig c = quickMission(4, 2);
  return c;
}

const raycast::StateGrid& cellPrior() {
  static const pipeline::PriorModel p = pipeline::loadPrior(kCell, 0.1);
  return *p.grid;
}

const Flight& flight() {
  static const Flight f = [] {
    Flight out;
    const auto t0 = std::chrono::steady_clock::now();
    const auto scene = nodes::loadScene(kCell);
    const Eigen::Vector3d start(scene.hall.start_xy.x(), scene.hall.start_xy.y(), 0.0);
    out.start = start.head<2>();
    test::Rig rig;
    auto* rec = rig.lcm.subscribeFunction(".*", +[](const lcm::ReceiveBuffer* rb, const std::string& ch, Flight* o) {
      const auto* d = static_cast<const std::uint8_t*>(rb->data);
      o->messages.push_back({ch, std::vector<std::uint8_t>(d, d + rb->data_size)});
    }, &out);
    const sim::MeshScene mesh = sim::MeshScene::fromScene(scene);
    sensors::EmbreeLidar lidar(mesh, sim::ScanSpec::lidar(1.0, 1.0), true, 1);
    nodes::HuskyConfig hc;
    hc.start_pose = start;
    hc.cmd_timeout_us = 500000;
    nodes::HuskySim husky(rig.bus, hc, nodes::CollisionMap::fromScene(scene));
    nodes::RendererConfig rc;
    rc.lidar_height_m = kLidarHeight;
    nodes::RendererNode renderer(rig.bus, rc, lidar);
    localization::LocalizerConfig lc;
    lc.base_T_lidar.translation() = Eigen::Vector3d(0, 0, kLidarHeight);
    nodes::SlamCore slam(lc, {}, bridge::fromPlanar(start.x(), start.y(), start.z()), {});
    nodes::SlamNode slam_node(rig.bus, slam);
    nodes::NavNode nav(rig.bus, test::navConfig(scene));
    nodes::SimScanBackend backend(mesh, sim::ScanSpec::terrestrial(4.0));
    nodes::LeicaConfig leica_cfg;
    leica_cfg.duration_s = 3.0;
    leica_cfg.sensor_height_m = cellMission().terrestrial.sensor_height_m;
    leica_cfg.out_dir = flightDir() / "scans";
    nodes::LeicaNode leica(rig.bus, leica_cfg, backend);
    nodes::ControllerConfig cc;
    cc.journal_path = flightDir() / "journal.json";
    cc.mission.max_sps = cellMission().total_scans + 2;  // the planner ends the mission (DONE), not the SP count
    nodes::ControllerNode ctl(rig.bus, cc, start.head<2>());
    out.run_dir = flightDir() / "planner";
    nodes::PlannerNode planner(rig.bus, plannerConfig(), cellPrior(), start.head<2>(), cellMission(), out.run_dir);
    Eigen::Vector2d last = start.head<2>();
    bool ended = false;
    for (int k = 0; k < 100 * 900 && !ended; ++k) {
      rig.tick();
      const Eigen::Vector2d xy = husky.base().state().gt_pose.head<2>();
      out.driven_m += (xy - last).norm();
      last = xy;
      if (k % 10 == 0) out.max_loc_err_m = std::max(out.max_loc_err_m, (slam.estimate().pose.translation().head<2>() - xy).norm());
      for (const auto& t : ctl.transitions()) ended = ended || (t.from == M::EndOfExperiment && t.to == M::Idle);
    }
    for (int k = 0; k < 10; ++k) rig.tick();  // the last MISSION_STATE reaches the planner
    rig.lcm.unsubscribe(rec);
    out.sim_s = static_cast<double>(rig.clock.nowUs()) * 1e-6;
    out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.replies = planner.replies();
    out.sps = planner.sps();
    out.transitions = ctl.transitions();
    for (const auto& t : out.transitions) out.seq += std::string(navigation::toString(t.to)) + " (" + t.cause + ") @" + std::to_string(t.time_s) + "\n";
    out.contacts = husky.collisions();
    out.scans_written = leica.done();
    out.end = husky.base().state().gt_pose.head<2>();
    out.core_path_m = planner.core().pathLength();
    out.decisions = planner.decisionTimes();
    out.counters = planner.counters();
    out.stop_reason = planner.stopReason();
    out.finished = planner.finished();
    out.final_state = ctl.state();
    ctl.writeTimeline(out.run_dir + "/mission_timeline.png");
    return out;
  }();
  return f;
}

}  // namespace

namespace {

// The planner's inputs of the flight, replayed.
void replayWithGarbageTruth(const Flight& f) {
  ASSERT_FALSE(f.replies.empty());
  // The planner's inputs of that mission replayed into a fresh planner, every GROUND_TRUTH_POSE
  // and every sweep's sensor_position (the simulator's truth) replaced by garbage.
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "planner");
  nodes::PlannerNode planner(bus, plannerConfig(), cellPrior(), f.start, cellMission());
  Rng rng(3);
  for (const auto& m : f.messages) {
    std::vector<std::uint8_t> data = m.data;
    if (m.channel == msgs::kGroundTruthPose) {
      ess_msgs::pose_cov_t p;
      ASSERT_GT(p.decode(data.data(), 0, static_cast<int>(data.size())), 0);
      for (double& x : p.position) x = 50 * rng.normal();
      const Eigen::Quaterniond q = Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
      p.orientation[0] = q.w(), p.orientation[1] = q.x(), p.orientation[2] = q.y(), p.orientation[3] = q.z();
      data.resize(static_cast<std::size_t>(p.getEncodedSize()));
      p.encode(data.data(), 0, static_cast<int>(data.size()));
    } else if (m.channel == msgs::kLidarScan) {
      ess_msgs::lidar_scan_t s;
      ASSERT_GT(s.decode(data.data(), 0, static_cast<int>(data.size())), 0);
      for (double& x : s.sensor_position) x = 50 * rng.normal();
      data.resize(static_cast<std::size_t>(s.getEncodedSize()));
      s.encode(data.data(), 0, static_cast<int>(data.size()));
    } else if (m.channel == msgs::kNextSpReply) {
      continue;  // the live planner's answers
    }
    lcm.publish(m.channel, data.data(), static_cast<unsigned>(data.size()));
    bus.drain();
  }
  for (const auto& c : bus.subscribedChannels()) EXPECT_NE(c, msgs::kGroundTruthPose);
  ASSERT_EQ(planner.replies().size(), f.replies.size());
  for (std::size_t k = 0; k < f.replies.size(); ++k) {
    EXPECT_EQ(planner.replies()[k].request_id, f.replies[k].request_id) << k;
    EXPECT_EQ(planner.replies()[k].status, f.replies[k].status) << k;
    EXPECT_EQ(planner.replies()[k].x_m, f.replies[k].x_m) << k;
    EXPECT_EQ(planner.replies()[k].y_m, f.replies[k].y_m) << k;
    EXPECT_EQ(planner.replies()[k].reason, f.replies[k].reason) << k;
  }
  ASSERT_EQ(planner.sps().size(), f.sps.size());
  for (std::size_t k = 0; k < f.sps.size(); ++k) {
    EXPECT_EQ(planner.sps()[k].xy, f.sps[k].xy) << k;
    EXPECT_EQ(planner.sps()[k].status, f.sps[k].status) << k;
    EXPECT_EQ(planner.sps()[k].gain, f.sps[k].gain) << k;
  }
  EXPECT_TRUE(planner.finished());
}

}  // namespace

TEST(PlannerMissionTest, FliesTheCellWorldToEndOfExperimentAtTheStartAndNeverReadsTheTruth) {
  const Flight& f = flight();
  EXPECT_EQ(f.final_state, M::Idle) << f.seq;
  EXPECT_TRUE(f.finished) << f.seq;
  EXPECT_GE(f.scans_written, 2u) << f.seq;
  EXPECT_EQ(f.contacts, 0u);
  EXPECT_LT((f.end - f.start).norm(), 0.6) << "not back at the start: " << f.end.transpose();
  bool eoe = false;
  for (const auto& t : f.transitions) eoe = eoe || t.to == M::EndOfExperiment;
  EXPECT_TRUE(eoe) << f.seq;
  // Every SP scanned or skipped with its reason; the scans are the Leica's.
  ASSERT_FALSE(f.sps.empty());
  std::size_t scanned = 0;
  for (const auto& s : f.sps) {
    EXPECT_TRUE(s.status == "scanned" || (s.status == "skipped" && !s.reason.empty())) << s.index << " " << s.status;
    scanned += s.status == "scanned";
  }
  EXPECT_EQ(scanned, f.scans_written) << f.seq;
  EXPECT_EQ(f.sps.front().phase, "pk");  // the start scan is the PK's first SP
  EXPECT_GT(f.counters.lidar_integrated, f.counters.lidar_at_sps);  // sweeps while driving too
  EXPECT_EQ(f.counters.lidar_no_pose, 0);
  EXPECT_GE(f.counters.precomputed, 1);  // computed while the terrestrial scan ran
  ASSERT_FALSE(f.replies.empty());
  EXPECT_EQ(f.replies.back().status, +Reply::DONE);  // the planner ended it: its budget, back to the start
  EXPECT_EQ(f.stop_reason, f.replies.back().reason);
  EXPECT_EQ(scanned, static_cast<std::size_t>(cellMission().total_scans)) << f.stop_reason;
  const auto rows = io::readSpsCsv(f.run_dir + "/sps.csv");
  EXPECT_EQ(rows.size(), f.sps.size());
  const Json j = Json::parse(io::readFile(f.run_dir + "/planner.json"));
  EXPECT_TRUE(j.at("finished").get<bool>());
  EXPECT_TRUE(std::filesystem::exists(f.run_dir + "/sps.png"));
  const double mean = f.decisions.empty() ? 0 : std::accumulate(f.decisions.begin(), f.decisions.end(), 0.0) / f.decisions.size();
  const double worst = f.decisions.empty() ? 0 : *std::max_element(f.decisions.begin(), f.decisions.end());
  std::printf("[ mission  ] sim %.1f s, wall %.1f s, %zu scans, %zu SPs (%zu skipped), driven %.1f m (core path %.1f m), "
              "localization error max %.3f m, decisions %zu: mean %.3f s, max %.3f s; replies %ld (%ld ready before the "
              "request, %ld repeated); sweeps %ld received, %ld integrated (%ld at SPs), %.1f ms each; %s\n",
              f.sim_s, f.wall_s, f.scans_written, f.sps.size(), f.sps.size() - scanned, f.driven_m, f.core_path_m, f.max_loc_err_m,
              f.decisions.size(), mean, worst, f.counters.replies, f.counters.precomputed, f.counters.repeated, f.counters.lidar_received,
              f.counters.lidar_integrated, f.counters.lidar_at_sps,
              f.counters.lidar_integrated ? 1e3 * f.counters.integrate_s / f.counters.lidar_integrated : 0.0, f.stop_reason.c_str());
  for (const auto& s : f.sps)
    std::printf("[ mission  ]   %d %s (%.2f, %.2f) gain %zu path %.1f m decision %.3f s %s %s\n", s.index, s.phase.c_str(), s.xy.x(),
                s.xy.y(), s.gain, s.path_m, s.decision_s, s.status.c_str(), s.reason.c_str());
  // The planner's run directory (and the controller's timeline) kept under ESS_PLANNER_RUN_DIR when set.
  if (const char* keep = std::getenv("ESS_PLANNER_RUN_DIR")) {
    std::filesystem::create_directories(keep);
    std::filesystem::copy(f.run_dir, keep, std::filesystem::copy_options::recursive | std::filesystem::copy_options::overwrite_existing);
  }
  // The same planner inputs with the ground truth replaced by garbage: the same SPs.
  replayWithGarbageTruth(f);
}
