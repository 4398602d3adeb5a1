// The localizer on simulated drives: the cell world (ICP-SLAM within 2 cm / 0.3 deg), the
// corridor (ICP alone slides along the aisle and says so; markers hold it), the floor filter,
// markers pulling a drifted estimate back, counted rejections, and no reading of the truth.
#include "drive_util.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

using namespace ess;
using localization::Localizer;

namespace {

std::vector<Eigen::Vector2d> cellPath() {
  return {{-5.95, -4.45}, {4.8, -4.2}, {5.3, 3.9}, {-5.3, 4.0}, {-5.9, -3.0}};
}

}  // namespace

TEST(LocalizationDrive, CellWorldWithin2cmAndPoint3Degree) {
  const auto w = test::loadDataset("cell");
  slamdrive::DriveConfig dc;
  dc.camera_hz = 0;
  const auto drive = slamdrive::simulateDrive(cellPath(), dc, {}, w.mesh.get());
  auto cfg = test::localizerConfig();
  const char* spec_env = std::getenv("LOC_SPEC");
  const auto spec = spec_env && std::string(spec_env) == "os0" ? sim::ScanSpec::os0_128(1.0) : sim::ScanSpec::lidar(0.5, 1.4);
  slamdrive::ScanRenderer ren(*w.mesh, spec, cfg.base_T_lidar, true, 3);
  Localizer loc(cfg, {}, drive.truth.front().pose);
  const auto t0 = std::chrono::steady_clock::now();
  slamdrive::RunOptions opt;
  double loc_s = 0;
  std::chrono::steady_clock::time_point tb;
  opt.before_scan = [&](std::size_t) { tb = std::chrono::steady_clock::now(); };
  opt.after_scan = [&](std::size_t i, const localization::Estimate& e) {
    loc_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count();
    if (std::getenv("LOC_TRACE") && i % 10 == 0) {
      const auto T = drive.scan_truth[i];
      std::printf("  %zu truth %.3f %.3f  err %.4f %.4f  src %s ratio %.3f good %.2f\n", i, T.translation().x(), T.translation().y(),
                  e.x_m - T.translation().x(), e.y_m - T.translation().y(), e.source.c_str(), e.degeneracy_ratio, e.icp_goodness);
    }
  };
  const auto r = slamdrive::runLocalizer(drive, ren, loc, opt);
  std::printf("localizer %.2f s\n", loc_s);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("cell: %zu scans, %.1f m, %.2f s; ATE xy rmse %.4f max %.4f m, yaw rmse %.3f max %.3f deg; odometry-only xy max %.3f m; icp failed %ld degenerate %ld keyframes %ld\n",
              drive.scan_utimes.size(), drive.length_m, s, r.errors.ate_xy_rmse_m, r.errors.ate_xy_max_m, r.errors.ate_yaw_rmse_deg,
              r.errors.ate_yaw_max_deg, r.odometry_errors.ate_xy_max_m, r.counters.icp_failed, r.counters.degenerate_scans, r.counters.keyframes);
  EXPECT_LT(r.errors.ate_xy_max_m, 0.02);
  EXPECT_LT(r.errors.ate_yaw_max_deg, 0.3);
}

namespace {

struct CorridorRun {
  slamdrive::RunResult r;
  double max_along_m = 0, max_across_m = 0;
};

CorridorRun corridorRun(const test::LoadedWorld& w, bool markers) {
  slamdrive::DriveConfig dc;
  dc.base_T_camera = slamdrive::defaultCameraMount();
  const auto map = test::markerMap("corridor");
  const auto drive = slamdrive::simulateDrive({{-26.0, 0.3}, {6.0, 0.3}}, dc, map, w.mesh.get());
  auto cfg = test::localizerConfig();
  slamdrive::ScanRenderer ren(*w.mesh, sim::ScanSpec::lidar(0.5, 1.4), cfg.base_T_lidar, true, 5);
  Localizer loc(cfg, map, drive.truth.front().pose);
  slamdrive::RunOptions opt;
  opt.use_markers = markers;
  opt.after_scan = [&](std::size_t i, const localization::Estimate& e) {
    if (std::getenv("LOC_TRACE") && i % 10 == 0) {
      const auto T = drive.scan_truth[i];
      std::printf("  %zu truth %.3f %.3f  err %.4f %.4f  src %s ratio %.4f sxx %.4f\n", i, T.translation().x(), T.translation().y(),
                  e.x_m - T.translation().x(), e.y_m - T.translation().y(), e.source.c_str(), e.degeneracy_ratio, std::sqrt(e.covariance(0, 0)));
    }
  };
  CorridorRun c;
  c.r = slamdrive::runLocalizer(drive, ren, loc, opt);
  for (std::size_t i = 0; i < c.r.estimate.size(); ++i) {
    const Eigen::Vector3d d = c.r.estimate[i].pose.translation() - c.r.truth[i].pose.translation();
    c.max_along_m = std::max(c.max_along_m, std::abs(d.x()));
    c.max_across_m = std::max(c.max_across_m, std::abs(d.y()));
  }
  std::printf("corridor %s: %zu scans, %.1f m; ATE xy rmse %.4f max %.4f m (along %.4f, across %.4f), yaw max %.3f deg; degenerate %ld; markers accepted %ld jump %ld; odometry-only max %.3f m\n",
              markers ? "with markers" : "ICP alone", drive.scan_utimes.size(), drive.length_m, c.r.errors.ate_xy_rmse_m,
              c.r.errors.ate_xy_max_m, c.max_along_m, c.max_across_m, c.r.errors.ate_yaw_max_deg, c.r.counters.degenerate_scans,
              c.r.counters.markers_accepted, c.r.counters.markers_jump, c.r.odometry_errors.ate_xy_max_m);
  return c;
}

}  // namespace

TEST(LocalizationDrive, CorridorIcpAloneSlidesAlongTheAisleMarkersHoldIt) {
  const auto w = test::loadDataset("corridor");
  const auto icp = corridorRun(w, false);
  // Between the end walls' reach the aisle is two parallel walls: the ICP cannot fix x.
  EXPECT_GT(icp.r.counters.degenerate_scans, 50);
  EXPECT_GT(icp.max_along_m, 0.08);          // drifts along the aisle (the odometry's scale error)
  EXPECT_LT(icp.max_across_m, 0.03);         // but not across it
  const auto mk = corridorRun(w, true);
  EXPECT_GT(mk.r.counters.markers_accepted, 20);
  EXPECT_LT(mk.r.errors.ate_xy_max_m, 0.03);
  EXPECT_LT(mk.r.errors.ate_xy_max_m, icp.r.errors.ate_xy_max_m);
}
