#include "bench_mrpt_icp_slam.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/nodes/trial.hpp"
#include "ess/nodes/rawlog_export.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/world/scene.hpp"
#include "slam_drive.hpp"

#include <ess_msgs/pose_cov_t.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace ess::bench {
namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// icp-slam_demo_classic.ini (MRPT's config_files/icp-slam) without the GUI and with the path log.
const char* kIni = R"([ICP]
maxIterations = 80
minAbsStep_trans = 1e-6
minAbsStep_rot = 1e-6
thresholdDist = 0.3
thresholdAng_DEG = 5
ALFA = 0.8
smallestThresholdDist = 0.05
onlyClosestCorrespondences = true
onlyUniqueRobust = true
ICP_algorithm = icpClassic
corresponding_points_decimation = 5

[MappingApplication]
rawlog_file = RAWLOG
rawlog_offset = 0
logOutput_dir = OUTDIR
LOG_FREQUENCY = 1000000
SAVE_3D_SCENE = 0
SAVE_POSE_LOG = 0
CAMERA_3DSCENE_FOLLOWS_ROBOT = 0
SHOW_PROGRESS_3D_REAL_TIME = 0
SHOW_PROGRESS_3D_REAL_TIME_DELAY_MS = 0
SHOW_LASER_SCANS_3D = false
localizationLinDistance = 0.2
localizationAngDistance = 5
insertionLinDistance = 1.2
insertionAngDistance = 45.0
minICPgoodnessToAccept = 0.40
matchAgainstTheGrid = 0
occupancyGrid_count = 0
gasGrid_count = 0
landmarksMap_count = 0
beaconMap_count = 0
pointsMap_count = 1
likelihoodMapSelection = -1

[MappingApplication_pointsMap_00_insertOpts]
minDistBetweenLaserPoints = 0.05
fuseWithExisting = false
isPlanarMap = 1
)";

std::string replaceAll(std::string s, const std::string& a, const std::string& b) {
  for (std::size_t k = s.find(a); k != std::string::npos; k = s.find(a, k + b.size())) s.replace(k, a.size(), b);
  return s;
}

}  // namespace

MrptIcpSlamRun runMrptIcpSlam(const std::vector<io::RawlogRecord>& recs, const std::vector<localization::StampedPose>& truth,
                              const std::string& dir) {
  MrptIcpSlamRun out;
  const std::string app = "/usr/bin/icp-slam";
  if (!std::filesystem::exists(app)) {
    out.why = app + " is missing (Debian package mrpt-apps)";
    return out;
  }
  std::filesystem::create_directories(dir);
  const std::string rawlog = dir + "/drive2d.rawlog", outdir = dir + "/icp-slam", ini = dir + "/icp-slam.ini";
  io::writeRawlog(rawlog, recs, io::rawlogTimeOffset(recs));  // MRPT reads the time 0 as none
  io::writeFileAtomic(ini, replaceAll(replaceAll(kIni, "RAWLOG", rawlog), "OUTDIR", outdir));
  std::filesystem::remove_all(outdir);
  const double t0 = now();
  const int rc = std::system(("timeout 1200 " + app + " '" + ini + "' > '" + dir + "/icp-slam.log' 2>&1").c_str());
  out.wall_s = now() - t0;
  if (rc != 0) {
    out.why = "icp-slam failed (exit " + std::to_string(rc) + "), see " + dir + "/icp-slam.log";
    return out;
  }
  // Step k is rawlog entry k (observations-only rawlog: one entry a step).
  std::vector<localization::StampedPose> est;
  std::ifstream path(outdir + "/log_estimated_path.txt"), times(outdir + "/log_times.txt");
  std::string line;
  double sum_s = 0;
  std::vector<double> step_s;
  while (std::getline(times, line)) {
    std::istringstream l(line);
    double t = 0;
    if (l >> t) step_s.push_back(t);
  }
  while (std::getline(path, line)) {
    std::istringstream l(line);
    long k;
    double x, y, phi;
    if (!(l >> k >> x >> y >> phi) || k < 0 || k >= static_cast<long>(recs.size())) continue;
    if (recs[static_cast<std::size_t>(k)].kind != io::RawlogRecord::Kind::Laser) continue;
    localization::StampedPose p;
    p.t_s = static_cast<double>(recs[static_cast<std::size_t>(k)].utime()) * 1e-6;
    p.pose = bridge::fromPlanar(x, y, phi);
    est.push_back(p);
    ++out.scans;
    if (k < static_cast<long>(step_s.size())) sum_s += step_s[static_cast<std::size_t>(k)];
  }
  if (est.empty()) {
    out.why = "icp-slam wrote no path (" + outdir + "/log_estimated_path.txt)";
    return out;
  }
  // icp-slam's path is in the odometry frame, from the first odometry pose: started, as ours, at
  // the true initial pose (the truth nearest its first scan).
  {
    const localization::StampedPose* t0 = &truth.front();
    for (const auto& t : truth)
      if (std::abs(t.t_s - est.front().t_s) < std::abs(t0->t_s - est.front().t_s)) t0 = &t;
    const Eigen::Isometry3d T = t0->pose * est.front().pose.inverse();
    for (auto& p : est) p.pose = T * p.pose;
  }
  out.ran = true;
  out.ms_per_scan = sum_s / out.scans;  // log_times.txt is in ms
  out.errors = localization::compareTrajectories(est, truth, 0.011, 1.0);
  return out;
}

Json benchSlamMrpt(const std::string& src, const std::string& scratch) {
  const std::string dir = scratch + "/slam_mrpt";
  std::filesystem::create_directories(dir);
  auto P = nodes::readNodesParams(src + "/params/deploy/nodes.ini");
  const auto scene = nodes::loadScene(src + "/datasets/worlds/cell");
  const std::string log = dir + "/drive.lcm";
  const long scans = nodes::recordDrive(scene, P, nodes::parseDrive("0.5,0,8;0,0.6,5.24;0.5,0,7"), log);
  std::vector<localization::StampedPose> truth;
  for (const auto& e : io::readLcmLog(log)) {
    if (e.channel != msgs::kGroundTruthPose) continue;
    ess_msgs::pose_cov_t m;
    std::string err;
    if (!bridge::decode(e.data.data(), e.data.size(), m, err)) continue;
    truth.push_back({static_cast<double>(m.utime) * 1e-6, *bridge::poseFromArrays(m.position, m.orientation)});
  }
  Json r = Json::object();
  r["slam_cell.mrpt_icp_slam.drive"] = "cell world, ess-trial's default drive (4 m, U-turn, 3.5 m), OS0 of params/deploy/nodes.ini";
  r["slam_cell.mrpt_icp_slam.drive_scans"] = scans;
  // Ours on the 3D scans.
  {
    nodes::SlamCore core(P.localization, {}, truth.front().pose, P.slam);
    const double t0 = now();
    nodes::replayLcmLog(log, core);
    const double s = now() - t0;
    const auto e = localization::compareTrajectories(core.trajectory(), truth, 0.011, 1.0);
    r["slam_cell.mrpt_icp_slam.ours_ms_per_scan"] = 1e3 * s / std::max<std::size_t>(1, core.trajectory().size());
    r["slam_cell.mrpt_icp_slam.ours_ate_xy_m"] = e.ate_xy_rmse_m;
    r["slam_cell.mrpt_icp_slam.ours_ate_yaw_deg"] = e.ate_yaw_rmse_deg;
  }
  nodes::ExportOptions opt;
  opt.planar = true;
  auto recs = nodes::lcmLogToRawlog(log, P.localization.base_T_lidar, opt);
  // Without the velocities: MRPT 2.5's pose extrapolator (CRobot2DPoseEstimator) turned the
  // simulated drive's velocities into NaN poses right after the first ICP correction.
  for (auto& rec : recs) rec.odometry.has_velocity = false;
  const auto m = runMrptIcpSlam(recs, truth, dir);
  r["slam_cell.mrpt_icp_slam.ran"] = m.ran;
  if (!m.ran) {
    r["slam_cell.mrpt_icp_slam.why"] = m.why;
    return r;
  }
  r["slam_cell.mrpt_icp_slam.ms_per_scan"] = m.ms_per_scan;
  r["slam_cell.mrpt_icp_slam.wall_s"] = m.wall_s;
  r["slam_cell.mrpt_icp_slam.scans"] = m.scans;
  r["slam_cell.mrpt_icp_slam.ate_xy_m"] = m.errors.ate_xy_rmse_m;
  r["slam_cell.mrpt_icp_slam.ate_yaw_deg"] = m.errors.ate_yaw_rmse_deg;
  r["slam_cell.mrpt_icp_slam.input"] = "2D: per azimuth (1024 rays) the nearest OS0 return 0.2-2 m above the floor";
      std::error_code ec;
  std::filesystem::remove(log, ec);
  return r;
}

Json benchSlamMrptFactory(const std::string& src, const std::string& scratch) {
  // The `slam` benchmark's factory drive (apps/ess-bench/slam_drive.hpp, ess::slamdrive): the same
  // path, odometry and OS0-128 scans (same seeds), as 2D scans for icp-slam.
  const auto params = pipeline::readEssParams(src + "/params/ess.ini");
  localization::LocalizerConfig cfg = params.localization;
  localization::setMounts(cfg, params.sensors.robot);
  const auto w = io::loadWorld(src + "/datasets/worlds/factory");
  const auto scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto mesh = sim::MeshScene::fromScene(scene);
  slamdrive::DriveConfig dc;
  const auto d = slamdrive::simulateDrive(factoryDrivePath(src, 200.0), dc, {}, &mesh);
  slamdrive::ScanRenderer ren(mesh, sim::ScanSpec::os0_128(cfg.base_T_lidar.translation().z()), cfg.base_T_lidar, true, 11);
  std::vector<io::RawlogRecord> recs;
  for (const auto& o : d.odometry) {
    io::RawlogRecord r;
    r.kind = io::RawlogRecord::Kind::Odometry;
    r.odometry = {o.utime, o.x_m, o.y_m, o.yaw_rad, false, 0.0, 0.0};
    recs.push_back(r);
  }
  sensors::RangeImage img;
  for (std::size_t i = 0; i < d.scan_utimes.size(); ++i) {
    ren.render(d, i, img);
    io::RawlogRecord r;
    r.kind = io::RawlogRecord::Kind::Laser;
    r.laser = nodes::planarScanOf(img, cfg.base_T_lidar);
    r.laser.utime = d.scan_utimes[i];
    recs.push_back(std::move(r));
  }
  std::stable_sort(recs.begin(), recs.end(), [](const io::RawlogRecord& a, const io::RawlogRecord& b) { return a.utime() < b.utime(); });
  // The truth at the scans (what the `slam` benchmark compares ours with).
  std::vector<localization::StampedPose> truth;
  for (std::size_t i = 0; i < d.scan_utimes.size(); ++i) truth.push_back({static_cast<double>(d.scan_utimes[i]) * 1e-6, d.scan_truth[i]});
  const auto m = runMrptIcpSlam(recs, truth, scratch + "/slam_mrpt_factory");
  Json r = Json::object();
  r["slam.mrpt_icp_slam.ran"] = m.ran;
  if (!m.ran) {
    r["slam.mrpt_icp_slam.why"] = m.why;
    return r;
  }
  r["slam.mrpt_icp_slam.drive"] = "the slam benchmark's factory drive (PK path, OS0-128 at 10 Hz, same seeds) as 2D scans";
  r["slam.mrpt_icp_slam.path_m"] = d.length_m;
  r["slam.mrpt_icp_slam.scans"] = m.scans;
  r["slam.mrpt_icp_slam.ms_per_scan"] = m.ms_per_scan;
  r["slam.mrpt_icp_slam.wall_s"] = m.wall_s;
  r["slam.mrpt_icp_slam.ate_xy_m"] = m.errors.ate_xy_rmse_m;
  r["slam.mrpt_icp_slam.ate_xy_max_m"] = m.errors.ate_xy_max_m;
  r["slam.mrpt_icp_slam.ate_yaw_deg"] = m.errors.ate_yaw_rmse_deg;
  r["slam.mrpt_icp_slam.input"] = "2D: per azimuth (1024 rays) the nearest OS0 return 0.2-2 m above the floor; odometry without velocities";
  return r;
}

}  // namespace ess::bench
