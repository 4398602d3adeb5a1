// ess-slam's classes in-process over memq:// (issue #12): a short simulated drive in the small
// hall (the Husky with odometry drift and slip, the Embree LiDAR), LOCALIZATION_POSE published
// close to the truth; the truth (GROUND_TRUTH_POSE, the scans' sensor pose) never changes the
// output; the same drive replayed from an LCM log; exported as a rawlog and localized from it;
// the ess-slam tool on the log and on bad input.
#include "ess/bridge/convert.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/io/rawlog_io.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/params.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/nodes/trial.hpp"
#include "ess/nodes/app.hpp"
#include "ess/common/error.hpp"
#include "ess/render/camera.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "rigs.hpp"

#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

using namespace ess;

namespace {

struct Event {
  std::string channel;
  std::vector<std::uint8_t> data;
};

struct Drive {
  std::vector<Event> events;                        ///< every message, in order
  std::vector<localization::StampedPose> truth;     ///< GROUND_TRUTH_POSE
};

constexpr double kLidarHeight = 0.8;

/// A drive of `seconds` in the small hall (box at x 3..4): forward with a gentle turn, then a
/// turn in place; odometry with the default drift and slip.
const Drive& drive() {
  static const Drive d = [] {
    Drive out;
    const auto scene = test::smallHall(true);
    const auto mesh = sim::MeshScene::fromScene(scene);
    lcm::LCM lcm("memq://");
    nodes::Bus bus(lcm, "test");
    nodes::SimClock clock(bus, {});
    nodes::HuskyConfig hc;
    hc.start_pose = Eigen::Vector3d(-2.0, -1.0, 0.0);
    hc.cmd_timeout_us = 1'000'000'000;
    hc.base.seed = 5;
    nodes::HuskySim husky(bus, hc, nodes::CollisionMap::fromScene(scene));
    sensors::EmbreeLidar lidar(mesh, sim::ScanSpec::lidar(1.0, 2.0), true, 1);
    nodes::RendererConfig rc;
    rc.lidar_height_m = kLidarHeight;
    nodes::RendererNode node(bus, rc, lidar);
    auto* sub = lcm.subscribeFunction(".*", +[](const lcm::ReceiveBuffer* rb, const std::string& ch, Drive* o) {
      o->events.push_back({ch, std::vector<std::uint8_t>(static_cast<const std::uint8_t*>(rb->data),
                                                        static_cast<const std::uint8_t*>(rb->data) + rb->data_size)});
      if (ch == msgs::kGroundTruthPose) {
        ess_msgs::pose_cov_t m;
        m.decode(rb->data, 0, static_cast<int>(rb->data_size));
        localization::StampedPose p;
        p.t_s = static_cast<double>(m.utime) * 1e-6;
        p.pose = *bridge::poseFromArrays(m.position, m.orientation);
        o->truth.push_back(p);
      }
    }, &out);
    auto cmd = [&](double v, double w) {
      bridge::VelocityCommand c;
      c.v_mps = v;
      c.w_radps = w;
      bus.publish(msgs::kCmdVel, bridge::toLcm(c));
    };
    auto run = [&](int ticks) {
      for (int i = 0; i < ticks; ++i) {
        clock.publishTick();
        bus.drain();
      }
    };
    run(1);
    cmd(0.6, 0.15);
    run(500);  // 5 s
    cmd(0.0, 0.6);
    run(200);  // 2 s
    cmd(0.5, 0.0);
    run(200);
    lcm.unsubscribe(sub);
    return out;
  }();
  return d;
}

localization::LocalizerConfig locConfig() {
  localization::LocalizerConfig c;
  c.base_T_lidar.translation() = Eigen::Vector3d(0, 0, kLidarHeight);
  return c;
}

Eigen::Isometry3d start() { return bridge::fromPlanar(-2.0, -1.0, 0.0); }

/// Replays `events` [from, to) over a fresh memq bus into a SlamNode (with `state`: its state
/// file); returns the LOCALIZATION_POSE messages.
std::vector<localization::StampedPose> replay(const std::vector<Event>& events, nodes::SlamCore& core,
                                              nodes::SlamStateFile* state = nullptr, std::size_t from = 0,
                                              std::size_t to = static_cast<std::size_t>(-1)) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "slam");
  nodes::SlamNode node(bus, core, state);
  std::vector<localization::StampedPose> out;
  bus.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [&](const ess_msgs::pose_cov_t& m) {
    localization::StampedPose p;
    p.t_s = static_cast<double>(m.utime) * 1e-6;
    p.pose = *bridge::poseFromArrays(m.position, m.orientation);
    out.push_back(p);
    EXPECT_GT(m.covariance[0], 0.0);  // x variance
    EXPECT_GT(m.covariance[35], 0.0);  // yaw variance
  });
  for (std::size_t i = from; i < std::min(to, events.size()); ++i) {
    const auto& e = events[i];
    lcm.publish(e.channel, e.data.data(), static_cast<unsigned>(e.data.size()));
    bus.drain();
  }
  return out;
}

double maxYawErrDeg(const localization::TrajectoryErrors& e) { return e.ate_yaw_max_deg; }

}  // namespace

TEST(SlamNodeTest, PublishesLocalizationPoseAtTheLidarRateCloseToTheTruth) {
  const auto& d = drive();
  nodes::SlamCore core(locConfig(), {}, start(), {});
  const auto poses = replay(d.events, core);
  long scans = 0;
  for (const auto& e : d.events) scans += e.channel == msgs::kLidarScan;
  EXPECT_GE(scans, 85);
  EXPECT_GE(static_cast<long>(poses.size()), scans - 2);  // one pose per scan used
  const auto err = localization::compareTrajectories(poses, d.truth, 0.011);
  std::printf("slam on the small-hall drive: %d poses, ATE x-y rmse %.4f m (max %.4f), yaw rmse %.3f deg (max %.3f)\n", err.matched,
              err.ate_xy_rmse_m, err.ate_xy_max_m, err.ate_yaw_rmse_deg, maxYawErrDeg(err));
  EXPECT_GE(err.matched, static_cast<int>(poses.size()) - 2);
  EXPECT_LT(err.ate_xy_max_m, 0.05);
  EXPECT_LT(maxYawErrDeg(err), 1.0);
  // The odometry alone drifted more (slip and drift are on).
  test::TempDir dir;
  core.writeOutputs(dir / "run");
  for (const char* f : {"trajectory.tum", "map.ply", "map.png", "map.yaml", "summary.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / ("run/" + std::string(f)))) << f;
  const auto tum = nodes::parseTum(io::readFile(dir / "run/trajectory.tum"), "trajectory.tum");
  ASSERT_EQ(tum.size(), core.trajectory().size());
  EXPECT_NEAR(tum.back().pose.translation().x(), core.trajectory().back().pose.translation().x(), 1e-4);
  const auto s = Json::parse(io::readFile(dir / "run/summary.json"));
  EXPECT_EQ(s["slam"]["published"].get<long>(), static_cast<long>(poses.size()));
  EXPECT_TRUE(s["slam"]["rejections"].contains("markers_unknown_id"));
}

TEST(SlamNodeTest, TrajectoryIsFlushedPeriodicallyInSensorTime) {
  const auto& d = drive();
  test::TempDir dir;
  nodes::SlamConfig sc;
  sc.flush_every_s = 2.0;
  nodes::SlamCore core(locConfig(), {}, start(), sc, {}, dir / "live");
  const auto poses = replay(d.events, core);
  ASSERT_GE(poses.size(), 80u);
  // ~9 s of scans at one flush per 2 s of sensor time, and no writeOutputs call: the file is there.
  const double span_s = core.trajectory().back().t_s - core.trajectory().front().t_s;
  EXPECT_EQ(core.flushes(), static_cast<long>(span_s / 2.0));
  ASSERT_TRUE(std::filesystem::exists(dir / "live/trajectory.tum"));
  const auto tum = nodes::parseTum(io::readFile(dir / "live/trajectory.tum"), "trajectory.tum");
  // A crash now would lose less than one flush period of poses: what is on disk is a prefix of the trajectory.
  ASSERT_FALSE(tum.empty());
  EXPECT_LE(tum.size(), core.trajectory().size());
  EXPECT_GE(tum.back().t_s, core.trajectory().back().t_s - 2.0);
  for (std::size_t i = 0; i < tum.size(); ++i) EXPECT_NEAR(tum[i].t_s, core.trajectory()[i].t_s, 1e-5);
  for (const auto& e : std::filesystem::directory_iterator(dir / "live"))  // atomic: no temporary left
    EXPECT_EQ(e.path().filename().string(), "trajectory.tum");
  // flush_every_s = 0: nothing written while running.
  nodes::SlamConfig off;
  off.flush_every_s = 0;
  nodes::SlamCore quiet(locConfig(), {}, start(), off, {}, dir / "quiet");
  replay(d.events, quiet);
  EXPECT_EQ(quiet.flushes(), 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "quiet/trajectory.tum"));
}

TEST(SlamNodeTest, TheTruthInTheMessagesNeverChangesTheEstimate) {
  const auto& d = drive();
  // No subscription to GROUND_TRUTH_POSE exists.
  for (const auto& c : nodes::SlamNode::channels()) EXPECT_NE(c, msgs::kGroundTruthPose);
  nodes::SlamCore a(locConfig(), {}, start(), {});
  const auto pa = replay(d.events, a);
  // The same drive with every scan's sensor pose forged and garbage ground truth in between.
  std::vector<Event> forged;
  int k = 0;
  for (const auto& e : d.events) {
    if (e.channel == msgs::kGroundTruthPose) {
      ess_msgs::pose_cov_t m;
      m.decode(e.data.data(), 0, static_cast<int>(e.data.size()));
      m.position[0] += 7.0;
      m.position[1] -= 3.0;
      forged.push_back({e.channel, std::vector<std::uint8_t>(static_cast<std::size_t>(m.getEncodedSize()))});
      m.encode(forged.back().data.data(), 0, m.getEncodedSize());
      continue;
    }
    if (e.channel == msgs::kLidarScan) {
      ess_msgs::lidar_scan_t m;
      m.decode(e.data.data(), 0, static_cast<int>(e.data.size()));
      m.sensor_position[0] = 100.0 + k;
      m.sensor_position[1] = -50.0;
      m.sensor_orientation[0] = std::cos(0.1 * ++k);
      m.sensor_orientation[3] = std::sin(0.1 * k);
      Event f{e.channel, std::vector<std::uint8_t>(static_cast<std::size_t>(m.getEncodedSize()))};
      m.encode(f.data.data(), 0, m.getEncodedSize());
      forged.push_back(std::move(f));
      continue;
    }
    forged.push_back(e);
  }
  nodes::SlamCore b(locConfig(), {}, start(), {});
  const auto pb = replay(forged, b);
  ASSERT_EQ(pa.size(), pb.size());
  ASSERT_GT(k, 50);
  for (std::size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(pa[i].t_s, pb[i].t_s);
    EXPECT_TRUE(pa[i].pose.isApprox(pb[i].pose, 1e-12)) << i;
  }
}

TEST(SlamNodeTest, LcmLogReplayGivesTheLiveResultAndTheToolRunsOnIt) {
  const auto& d = drive();
  test::TempDir dir;
  const std::string log = dir / "drive.lcm";
  {
    io::LcmLogWriter w(log);
    std::int64_t t = 0;
    for (const auto& e : d.events) w.write(t += 100, e.channel, e.data.data(), e.data.size());
    w.close();
  }
  nodes::SlamCore live(locConfig(), {}, start(), {});
  replay(d.events, live);
  nodes::SlamCore off(locConfig(), {}, start(), {});
  const auto rep = nodes::replayLcmLog(log, off);
  EXPECT_GT(rep.other, 0);  // GROUND_TRUTH_POSE among them, never fed
  ASSERT_EQ(off.trajectory().size(), live.trajectory().size());
  EXPECT_TRUE(off.trajectory().back().pose.isApprox(live.trajectory().back().pose, 1e-12));
  // The tool (its mount from a params file: the test's LiDAR height).
  test::writeText(dir / "p.ini", "@include " + std::string(ESS_SOURCE_DIR) + "/params/deploy/nodes.ini\n[robot]\nlidar_height_m = 0.8\n");
  const auto r = test::runTool("ess-slam", "--lcm-log " + log + " --run-dir " + dir / "out --params " + dir / "p.ini --start -2,-1,0", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = Json::parse(io::readFile(dir / "out/summary.json"));
  EXPECT_EQ(s["slam"]["poses"].get<long>(), static_cast<long>(live.trajectory().size()));
  // A truncated log: an error naming the file, exit 1.
  const std::string bytes = test::slurp(log);
  test::writeText(dir / "cut.lcm", bytes.substr(0, bytes.size() / 2));
  const auto bad = test::runTool("ess-slam", "--lcm-log " + dir / "cut.lcm" + " --run-dir " + dir / "out2", dir);
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("cut.lcm: truncated or corrupt"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out2/summary.json"));
  // The export for MRPT's tools, 2D, localized again from the rawlog.
  const auto ex = test::runTool("ess-slam", "export-rawlog " + log + " " + dir / "drive.rawlog --2d --params " + dir / "p.ini", dir);
  ASSERT_EQ(ex.status, 0) << ex.err;
  io::RawlogReport rr;
  auto recs = io::readRawlog(dir / "drive.rawlog", &rr);
  // The simulated clock starts at 0, which MRPT reads as "no time": the export shifts it.
  for (auto& r : recs) (r.kind == io::RawlogRecord::Kind::Laser ? r.laser.utime : r.odometry.utime) -= io::kSimEpochUs;
  EXPECT_GE(recs.front().utime(), 0);
  EXPECT_GT(rr.lasers, 85);
  EXPECT_GT(rr.odometry, 300);
  auto cfg = locConfig();
  nodes::adaptToRawlog(cfg, recs);
  nodes::SlamCore raw(cfg, {}, start(), {});
  nodes::feedRawlog(recs, raw);
  const auto err = localization::compareTrajectories(raw.trajectory(), d.truth, 0.011);
  std::printf("slam on the 2D rawlog export: %d poses, ATE x-y rmse %.4f m, yaw rmse %.3f deg\n", err.matched, err.ate_xy_rmse_m,
              err.ate_yaw_rmse_deg);
  EXPECT_GT(err.matched, 80);
  EXPECT_LT(err.ate_xy_rmse_m, 0.10);
}

TEST(SlamNodeTest, BadOdometryAndImagesAreCountedNotUsed) {
  nodes::SlamCore core(locConfig(), {}, start(), {}, [](auto&&...) { return std::vector<nodes::RawTag>{}; });
  localization::OdometrySample o;
  o.utime = 10;
  core.addOdometry(o);
  core.addOdometry(o);  // repeated
  o.utime = 5;
  core.addOdometry(o);  // back
  o.utime = 20;
  o.x_m = std::nan("");
  core.addOdometry(o);
  EXPECT_EQ(core.slamCounters().odometry_rejected, 3);
  sensors::CameraImage im;
  im.width = 4;
  im.height = 4;
  im.fx = 0;  // no intrinsics
  im.pixels.assign(16, 0);
  core.addImage(im);
  EXPECT_EQ(core.slamCounters().images_rejected, 1);
  EXPECT_EQ(core.estimate().x_m, -2.0);  // nothing moved it
}

TEST(SlamNodeTest, CameraMountIsTheRenderersOne) {
  nodes::CameraParams c;
  c.x_m = 0.3;
  c.z_m = 0.6;
  c.pitch_deg = 7;
  EXPECT_TRUE(c.inBase().isApprox(render::forwardCamera(0.3, 0.0, 0.6, 7.0), 1e-12));
}

TEST(TrialTest, RecordsATinyDriveAndReportsEveryLayout) {
  test::TempDir dir;
  const std::string src = ESS_SOURCE_DIR;
  test::writeText(dir / "p.ini", "@include " + src + "/params/deploy/nodes.ini\n[scanner.lidar]\npattern = grid\nh_res_deg = 1.0\nv_res_deg = 2.0\n");
  const auto P = nodes::readNodesParams(dir / "p.ini");
  const auto scene = nodes::loadScene(src + "/datasets/worlds/cell");
  // A collision is an error naming the obstacle, nothing written.
  EXPECT_THROW(nodes::recordDrive(scene, P, nodes::parseDrive("0.5,0,4;0,0.4,4;0.6,0,8"), dir / "bad.lcm"), IoError);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.lcm"));
  EXPECT_THROW(nodes::parseDrive("0.5,0"), std::invalid_argument);
  const long scans = nodes::recordDrive(scene, P, nodes::parseDrive("0.5,0,3"), dir / "drive.lcm");
  EXPECT_GE(scans, 29);
  // One marker 3 m ahead of the start, facing the robot, at the camera's height.
  test::writeText(dir / "ahead.ini", "[ahead]\nid = 11\nsize_m = 0.3\nx_m = -2.5\ny_m = -4.45\nz_m = 0.6\nyaw_deg = 180\n");
  std::vector<nodes::TrialLayout> layouts{{"none", {}}, {"ahead", {}}};
  for (const auto& m : render::readMarkers(dir / "ahead.ini")) layouts[1].markers.push_back({m.id, m.size_m, m.pose});
  bool have_camera = false;
  auto camera = [&](const std::vector<localization::MapMarker>& ms) -> std::unique_ptr<sensors::CameraSource> {
    std::vector<render::Marker> rm;
    for (const auto& m : ms) rm.push_back({"m", m.id, m.size_m, m.pose_world});
    render::CameraConfig cc;
    cc.camera_in_base = P.camera.inBase();
    cc.gray = true;
    try {
      auto c = std::make_unique<render::FboCamera>(scene, rm, cc);
      have_camera = true;
      return c;
    } catch (const std::exception&) {
      return nullptr;  // no EGL here: the markers are not seen
    }
  };
  auto detect = [](const std::vector<std::uint8_t>& g, int w, int h, double fx, double fy, double cx, double cy) {
    std::vector<nodes::RawTag> out;
    for (const auto& d : render::detectTag36h11(g, w, h, fx, fy, cx, cy, 1.0)) out.push_back({d.id, d.hamming, d.decision_margin, d.center_px, d.tag_in_camera});
    return out;
  };
  const auto s = nodes::runTrial(dir / "drive.lcm", scene, P, layouts, camera, detect, dir / "trial");
  for (const char* f : {"report.md", "report.html", "summary.json", "error_over_path.png", "error_map.png", "layouts/none/trajectory.tum",
                        "layouts/ahead/map.png"})
    EXPECT_TRUE(std::filesystem::exists(dir / ("trial/" + std::string(f)))) << f;
  for (const char* l : {"none", "ahead"}) {
    ASSERT_TRUE(s["layouts"].contains(l)) << l;
    EXPECT_GE(s["layouts"][l]["matched"].get<int>(), 25) << l;
    EXPECT_LT(s["layouts"][l]["ate_xy_rmse_m"].get<double>(), 0.05) << l;
  }
  const std::string md = io::readFile(dir / "trial/report.md");
  EXPECT_NE(md.find("| ahead | 1 |"), std::string::npos) << md;
  EXPECT_NE(io::readFile(dir / "trial/report.html").find("data:image/png;base64,"), std::string::npos);
  EXPECT_EQ(s["layouts"]["none"]["slam"]["markers_used"].get<long>(), 0);
  if (have_camera) {
    EXPECT_GT(s["layouts"]["ahead"]["slam"]["tag_detections"].get<long>(), 0);
  }
  std::printf("trial: none ATE %.4f m, ahead ATE %.4f m, %ld detections, %ld markers used (camera %s)\n",
              s["layouts"]["none"]["ate_xy_rmse_m"].get<double>(), s["layouts"]["ahead"]["ate_xy_rmse_m"].get<double>(),
              s["layouts"]["ahead"]["slam"]["tag_detections"].get<long>(), s["layouts"]["ahead"]["slam"]["markers_used"].get<long>(),
              have_camera ? "yes" : "no EGL");
}

// Issue #16 item 2: the state file a respawned ess-slam resumes from (the kill test of
// test_mission_kill_netns flies it). Its pose and odometry are written, read back under the same
// parent, refused under another or when damaged; the saved odometry primes the localizer, so the
// first odometry after the respawn moves the pose by the motion since the write.
TEST(SlamNodeTest, AStateFileResumesAtTheSavedPoseAndOdometryPredictsTheMotionSinceIt) {
  test::TempDir dir;
  const std::string path = dir / "slam.state";
  nodes::SlamStateFile none(path, "slam", 0.2);
  EXPECT_FALSE(none.resumed());
  EXPECT_TRUE(none.startPose(start()).isApprox(start()));
  localization::Estimate e;
  e.utime = 1'000'000;
  e.x_m = 4.5;
  e.y_m = 0.1;
  e.yaw_rad = 0.5;
  localization::OdometrySample o;
  o.utime = 990'000;
  o.x_m = 10;
  o.y_m = 20;
  o.yaw_rad = 0.25;
  none.update(e, o);
  e.utime += 100'000;  // 0.1 s later: within state_period_s, not written
  e.x_m = 99;
  none.update(e, o);
  EXPECT_EQ(none.writes(), 1);
  nodes::SlamStateFile back(path, "slam", 0.2);
  ASSERT_TRUE(back.resumed());
  EXPECT_TRUE(back.startPose(start()).isApprox(bridge::fromPlanar(4.5, 0.1, 0.5), 1e-12));
  // Primed with the saved odometry, the core moves by the odometry since: 1 m ahead along the
  // odometry's heading 0.25 rad, i.e. along 0.5 rad in the hall.
  nodes::SlamCore core(locConfig(), {}, back.startPose(start()), {});
  back.prime(core);
  o.utime = 2'000'000;
  o.x_m += std::cos(0.25);
  o.y_m += std::sin(0.25);
  core.addOdometry(o);
  EXPECT_NEAR(core.estimate().x_m, 4.5 + std::cos(0.5), 1e-6);
  EXPECT_NEAR(core.estimate().y_m, 0.1 + std::sin(0.5), 1e-6);
  // Another launcher's file (parent pid), a damaged one: not resumed.
  std::string text = test::slurp(path);
  test::writeText(path, std::regex_replace(text, std::regex("parent [0-9]+"), "parent 1"));
  EXPECT_FALSE(nodes::SlamStateFile(path, "slam", 0.2).resumed());
  test::writeText(path, text.substr(0, text.size() / 2));
  EXPECT_FALSE(nodes::SlamStateFile(path, "slam", 0.2).resumed());
  EXPECT_FALSE(nodes::SlamStateFile("", "slam", 0.2).resumed());
}

// Issue #16 item 3 (random kills): an ess-slam killed while driving resumed at its saved pose but
// built a new map there, so whatever that pose lacked stayed in every later pose (0.14-0.44 m
// off at the next SPs in the mission with random kills). The state's map file seeds the respawn
// with the map built so far: a respawn that starts 0.3 m and 3 deg off aligns back to it, one
// without it keeps the offset.
TEST(SlamNodeTest, ARespawnSeededWithTheMapSoFarAlignsToItAndLosesAResumeError) {
  const auto& d = drive();
  test::TempDir dir;
  const std::string path = dir / "slam.state";
  std::size_t half = d.events.size() / 2;
  auto life = [&](nodes::SlamCore& core, nodes::SlamStateFile* st, std::size_t from, std::size_t to) {
    return replay(d.events, core, st, from, to);
  };
  {
    nodes::SlamStateFile first(path, "slam", 0.0, 0.0);  // every pose, every map change
    nodes::SlamCore core(locConfig(), {}, start(), {});
    life(core, &first, 0, half);
    ASSERT_GT(first.mapWrites(), 0);
  }
  const std::string saved_state = test::slurp(path);  // as the kill left them (each life rewrites them)
  const std::string saved_map = test::slurp(path + ".map");
  const Eigen::Isometry3d off = bridge::fromPlanar(0.3, 0.0, 3.0 * M_PI / 180);
  auto resumedError = [&](bool with_map) {
    test::writeText(path, saved_state);
    test::writeText(path + ".map", saved_map);
    if (!with_map) std::filesystem::remove(path + ".map");
    nodes::SlamStateFile back(path, "slam", 0.0, 0.0);
    EXPECT_TRUE(back.resumed());
    EXPECT_EQ(back.resumedMapPoints() > 100, with_map) << back.resumedMapPoints();
    nodes::SlamCore core(locConfig(), {}, back.startPose(start()) * off, {});
    const auto poses = life(core, &back, half, d.events.size());
    const auto err = localization::compareTrajectories(poses, d.truth, 0.011);
    EXPECT_GT(err.matched, 20);
    std::printf("respawn 0.3 m / 3 deg off, %s the map so far: ATE x-y of the second life max %.3f m, rmse %.3f m\n",
                with_map ? "with" : "without", err.ate_xy_max_m, err.ate_xy_rmse_m);
    // The last second of the drive: settled.
    std::vector<localization::StampedPose> tail(poses.end() - std::min<std::size_t>(poses.size(), 10), poses.end());
    return localization::compareTrajectories(tail, d.truth, 0.011).ate_xy_max_m;
  };
  const double with_map = resumedError(true);
  const double without = resumedError(false);
  EXPECT_LT(with_map, 0.05);
  EXPECT_GT(without, 0.2);
  // A damaged map file, or one of another run, is not used.
  test::writeText(path, saved_state);
  test::writeText(path + ".map", "ess-slam-map 1 1 - 10\n");
  EXPECT_EQ(nodes::SlamStateFile(path, "slam", 0.0, 0.0).resumedMapPoints(), 0u);
  test::writeText(path + ".map", "ess-slam-map 1 " + std::to_string(::getppid()) + " - 10\nshort");
  EXPECT_EQ(nodes::SlamStateFile(path, "slam", 0.0, 0.0).resumedMapPoints(), 0u);
}
