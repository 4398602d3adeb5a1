// The mission report on a run directory the test writes: an LCM log with the simulator's and the
// localization's poses, the states, two contacts and a scan announced twice; a real simulated
// scan of the cell world with its truth; the planner's SPs with one unreachable.
#include "ess/bridge/convert.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/mission_report/mission_report.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/world/scene.hpp"
#include "../test_util.hpp"

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

using namespace ess;
namespace fs = std::filesystem;

namespace {
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

template <typename T>
void put(io::LcmLogWriter& w, std::int64_t t_us, const std::string& ch, const T& m) {
  std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  w.write(t_us, ch, b.data(), b.size());
}

ess_msgs::pose_cov_t pose(double x, double y, std::int64_t utime) {
  bridge::PoseWithCov p;
  p.utime = utime;
  p.pose = bridge::fromPlanar(x, y, 0.0);
  return bridge::toLcm(p);
}

ess_msgs::mission_state_t state(std::int8_t s, std::int64_t utime) {
  ess_msgs::mission_state_t m{};
  m.version = m.kVersion;
  m.utime = utime;
  m.state = s;
  m.cause = "test";
  return m;
}

ess_msgs::controller_state_t base(bool collided, std::int64_t utime) {
  ess_msgs::controller_state_t m{};
  m.version = m.kVersion;
  m.utime = utime;
  m.collided = collided;
  return m;
}
}  // namespace

TEST(MissionReport, TheLogThePlannerAndTheScansGiveTheKeysAndTheReport) {
  test::TempDir t;
  const std::string run = t / "run";
  fs::create_directories(run + "/scans");
  fs::create_directories(run + "/planner");
  const std::string world = src("datasets/worlds/cell");
  const auto w = io::loadWorld(world);
  const auto scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const Eigen::Vector2d s0 = w.hall.start_xy;

  // One scan at the start, 1 m up; the file carries a pose 2 cm off (the estimate).
  const auto mesh = sim::MeshScene::fromScene(scene);
  const auto spec = sim::ScanSpec::terrestrial(2.0);
  const Eigen::Isometry3d truth_pose(Eigen::Translation3d(s0.x(), s0.y(), 1.0));
  auto a = nodes::toAcquiredScan(sim::simulateScan(mesh, spec, truth_pose, 1), spec);
  a.scan.pose = Eigen::Translation3d(0.02, 0, 0) * truth_pose;
  a.scan.pose_kind = io::PoseKind::Estimated;
  const std::string scan_path = run + "/scans/scan_01.pcd";
  io::writeScan(scan_path, a.scan);
  io::writeScanTruth(io::truthPathOf(scan_path), a.truth);
  test::writeText(run + "/planner/sps.csv",
                  "index,phase,x_m,y_m,gain,path_m,decision_s,status,reason\n"
                  "1,pk," + std::to_string(s0.x()) + "," + std::to_string(s0.y()) + ",100,0,0,scanned,\n"
                  "2,nbs,3.0,3.0,50,4,0.1,skipped,unreachable: no path\n");

  // 4 m along +x in 10 s of simulated time; the estimate 1 cm to the side.
  {
    io::LcmLogWriter log(run + "/lcm.log");
    using M = ess_msgs::mission_state_t;
    put(log, 0, msgs::kMissionState, state(M::IDLE, 0));
    put(log, 1, msgs::kMissionState, state(M::SCANNING, 1000));
    put(log, 2, msgs::kMissionState, state(M::SCANNING, 2000));  // the same state again: not a change
    for (int k = 0; k <= 100; ++k) {
      const std::int64_t u = k * 100000;
      const double x = s0.x() + 4.0 * k / 100.0;
      put(log, 10 + 3 * k, msgs::kGroundTruthPose, pose(x, s0.y(), u));
      put(log, 11 + 3 * k, msgs::kLocalizationPose, pose(x, s0.y() + 0.01, u));
      put(log, 12 + 3 * k, msgs::kBaseState, base(k == 20 || k == 21 || k == 60, u));
    }
    ess_msgs::scan_done_t d{};
    d.version = d.kVersion;
    d.utime = 500000;
    d.request_id = 1;
    d.path = scan_path;
    d.num_points = static_cast<std::int64_t>(a.scan.returns());
    d.sensor_orientation[0] = 1;
    put(log, 400, msgs::kScanDone, d);
    put(log, 401, msgs::kScanDone, d);  // repeated: counted once
    put(log, 500, msgs::kMissionState, state(M::END_OF_EXPERIMENT, 10000000));
    put(log, 501, msgs::kMissionState, state(M::IDLE, 10100000));
    log.close();
  }

  report::MissionReportOptions o;
  o.run_dir = run;
  o.prior_dir = world;
  o.truth_dir = world;
  o.summary_path = t / "summary.json";
  o.wall_s = 12.5;
  const Json k = report::writeMissionReport(o);
  EXPECT_EQ(k["mission.state_final"], "IDLE");
  EXPECT_EQ(k["mission.reached_end_of_experiment"], true);
  EXPECT_EQ(k["mission.scans"], 1u);
  EXPECT_EQ(k["mission.contacts"], 2);
  EXPECT_EQ(k["mission.unreachable_sps"], 1);
  EXPECT_NEAR(k["mission.path_m"].get<double>(), 4.0, 1e-6);
  EXPECT_NEAR(k["mission.sim_s"].get<double>(), 10.1, 1e-9);
  EXPECT_DOUBLE_EQ(k["mission.wall_s"].get<double>(), 12.5);
  EXPECT_NEAR(k["localization.ate_xy_m"].get<double>(), 0.01, 1e-6);
  EXPECT_NEAR(k["localization.max_xy_m"].get<double>(), 0.01, 1e-6);
  EXPECT_TRUE(std::isfinite(k["mission.coverage_S_final"].get<double>()));
  EXPECT_GT(k["mission.coverage_SM_final"].get<double>(), 0.0);  // occupied voxels of the hall seen
  for (const char* f : {"report.md", "report.html", "path.png", "localization_error.png", "coverage.png"})
    EXPECT_TRUE(fs::exists(run + "/report/" + f)) << f;
  const std::string md = test::slurp(run + "/report/report.md");
  EXPECT_NE(md.find("END_OF_EXPERIMENT"), std::string::npos);
  EXPECT_NE(md.find("unreachable: no path"), std::string::npos);
  EXPECT_NE(md.find("scan_01.pcd"), std::string::npos);
  EXPECT_NE(md.find("20.0"), std::string::npos);  // the scan's estimated pose error, mm
  // The summary got the keys.
  const Json s = Json::parse(test::slurp(t / "summary.json"));
  EXPECT_EQ(s["mission.contacts"], 2);
}

TEST(MissionReport, AMissingLogIsAnErrorNamingTheRunAndNothingIsWritten) {
  test::TempDir t;
  fs::create_directories(t / "run");
  report::MissionReportOptions o;
  o.run_dir = t / "run";
  o.prior_dir = o.truth_dir = src("datasets/worlds/cell");
  try {
    report::writeMissionReport(o);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("lcm.log"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(t / "run/report"));
}

TEST(MissionReport, LocalizationErrorInterpolatesTheTruth) {
  std::vector<report::StampedPose2> truth{{0, 0, 0, 0}, {1, 1, 0, 0}, {2, 2, 0, 0}};
  std::vector<report::StampedPose2> est{{0.5, 0.5, 0.03, 0}, {1.5, 1.5, -0.04, 0}, {5, 9, 9, 0}};  // the last one after the truth ends
  const auto e = report::localizationError(truth, est);
  ASSERT_EQ(e.err_xy_m.size(), 2u);
  EXPECT_NEAR(e.err_xy_m[0], 0.03, 1e-12);
  EXPECT_NEAR(e.along_m[1], 1.5, 1e-12);
  EXPECT_NEAR(e.ate_xy_m, std::sqrt((0.03 * 0.03 + 0.04 * 0.04) / 2), 1e-12);
  EXPECT_NEAR(e.max_xy_m, 0.04, 1e-12);
  EXPECT_NEAR(e.path_m, 2.0, 1e-12);
}
