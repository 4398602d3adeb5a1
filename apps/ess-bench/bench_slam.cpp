#include "bench_slam.hpp"

#include "slam_drive.hpp"

#include "ess/io/params_file.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/world/scene.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;

struct Measured {
  slamdrive::RunResult r;
  std::vector<double> ms;
  double path_m = 0;
  std::size_t scans = 0;
};

Measured drive(const std::string& source_dir, const std::string& world, const std::vector<Eigen::Vector2d>& path,
               bool markers, const localization::LocalizerConfig& cfg) {
  const auto w = io::loadWorld(source_dir + "/datasets/worlds/" + world);
  const auto scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto mesh = sim::MeshScene::fromScene(scene);
  const auto map = markerMap(source_dir, world);
  slamdrive::DriveConfig dc;
  dc.base_T_camera = cfg.base_T_camera;
  const auto d = slamdrive::simulateDrive(path, dc, map, &mesh);
  slamdrive::ScanRenderer ren(mesh, sim::ScanSpec::os0_128(cfg.base_T_lidar.translation().z()), cfg.base_T_lidar, true, 11);
  localization::Localizer loc(cfg, map, d.truth.front().pose);
  Measured m;
  slamdrive::RunOptions opt;
  opt.use_markers = markers;
  Clock::time_point t0;
  opt.before_scan = [&](std::size_t) { t0 = Clock::now(); };
  opt.after_scan = [&](std::size_t, const localization::Estimate&) {
    m.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  };
  m.r = slamdrive::runLocalizer(d, ren, loc, opt);
  m.path_m = d.length_m;
  m.scans = d.scan_utimes.size();
  return m;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

}  // namespace

Json benchSlam(const std::string& source_dir) {
  const auto params = pipeline::readEssParams(source_dir + "/params/ess.ini");
  localization::LocalizerConfig cfg = params.localization;
  localization::setMounts(cfg, params.sensors.robot);
  localization::setCameraMount(cfg, 0.3, 0.0, 0.6, 0.0);  // the simulated Husky's [camera] defaults
  Json j = Json::object();
  const auto path = factoryDrivePath(source_dir, 200.0);
  const auto f = drive(source_dir, "factory", path, true, cfg);
  j["slam.drive"] = "factory: the PK plan's path (params/ess.ini) from the start through the SPs in 2-opt order (cut at 200 m, longer than the path); "
                    "OS0-128 at 10 Hz, 1 m/s, odometry 50 Hz with 1 % scale error, markers of params/markers/factory.ini";
  j["slam.path_m"] = f.path_m;
  j["slam.scans"] = static_cast<double>(f.scans);
  j["slam.ms_per_scan"] = mean(f.ms);
  j["slam.ms_per_scan_p95"] = pct(f.ms, 0.95);
  j["slam.target_ms_per_scan"] = 20.0;
  j["slam.ate_xy_m"] = f.r.errors.ate_xy_rmse_m;
  j["slam.ate_xy_max_m"] = f.r.errors.ate_xy_max_m;
  j["slam.target_ate_xy_m"] = 0.02;
  j["slam.ate_yaw_deg"] = f.r.errors.ate_yaw_rmse_deg;
  j["slam.ate_yaw_max_deg"] = f.r.errors.ate_yaw_max_deg;
  j["slam.target_ate_yaw_deg"] = 0.3;
  j["slam.rpe_xy_m_per_m"] = f.r.errors.rpe_xy_rmse_m;
  j["slam.odometry_ate_xy_m"] = f.r.odometry_errors.ate_xy_rmse_m;
  j["slam.odometry_ate_yaw_deg"] = f.r.odometry_errors.ate_yaw_rmse_deg;
  j["slam.icp_failed"] = static_cast<double>(f.r.counters.icp_failed);
  j["slam.degenerate_scans"] = static_cast<double>(f.r.counters.degenerate_scans);
  j["slam.markers_accepted"] = static_cast<double>(f.r.counters.markers_accepted);
  j["slam.keyframes"] = static_cast<double>(f.r.counters.keyframes);
  j["slam.loop_attempts"] = static_cast<double>(f.r.counters.loop_attempts);
  j["slam.loops_accepted"] = static_cast<double>(f.r.counters.loops_accepted);
  j["slam.loop_optimisations"] = static_cast<double>(f.r.counters.loop_optimisations);
  std::fprintf(stderr, "slam factory: %.0f m, %zu scans, %.1f ms/scan, ATE xy %.4f m (max %.4f), yaw %.3f deg; odometry %.3f m\n",
               f.path_m, f.scans, mean(f.ms), f.r.errors.ate_xy_rmse_m, f.r.errors.ate_xy_max_m, f.r.errors.ate_yaw_rmse_deg,
               f.r.odometry_errors.ate_xy_rmse_m);
  const auto c0 = drive(source_dir, "corridor", corridorDrivePath(), false, cfg);
  const auto c1 = drive(source_dir, "corridor", corridorDrivePath(), true, cfg);
  j["slam.corridor_path_m"] = c0.path_m;
  j["slam.corridor_ate_xy_m_icp_only"] = c0.r.errors.ate_xy_rmse_m;
  j["slam.corridor_ate_xy_max_m_icp_only"] = c0.r.errors.ate_xy_max_m;
  j["slam.corridor_degenerate_scans"] = static_cast<double>(c0.r.counters.degenerate_scans);
  j["slam.corridor_ate_xy_m_markers"] = c1.r.errors.ate_xy_rmse_m;
  j["slam.corridor_ate_xy_max_m_markers"] = c1.r.errors.ate_xy_max_m;
  j["slam.corridor_odometry_ate_xy_m"] = c0.r.odometry_errors.ate_xy_rmse_m;
  j["slam.corridor_ms_per_scan"] = mean(c0.ms);
  std::fprintf(stderr, "slam corridor: ICP alone ATE xy %.4f m (max %.4f), with markers %.4f m (max %.4f), odometry %.3f m\n",
               c0.r.errors.ate_xy_rmse_m, c0.r.errors.ate_xy_max_m, c1.r.errors.ate_xy_rmse_m, c1.r.errors.ate_xy_max_m,
               c0.r.odometry_errors.ate_xy_rmse_m);
  return j;
}

}  // namespace ess::bench
