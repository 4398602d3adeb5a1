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
  std::printf("cell: %zu scans, %.1f m, %.2f s; ATE xy rmse %.4f max %.4f m, yaw rmse %.3f max %.3f deg; odometry-only xy max %.3f m; icp failed %ld degenerate %ld keyframes %ld; loops: %ld attempted, %ld accepted, %ld optimisations\n",
              drive.scan_utimes.size(), drive.length_m, s, r.errors.ate_xy_rmse_m, r.errors.ate_xy_max_m, r.errors.ate_yaw_rmse_deg,
              r.errors.ate_yaw_max_deg, r.odometry_errors.ate_xy_max_m, r.counters.icp_failed, r.counters.degenerate_scans, r.counters.keyframes,
              r.counters.loop_attempts, r.counters.loops_accepted, r.counters.loop_optimisations);
  EXPECT_LT(r.errors.ate_xy_max_m, 0.02);
  EXPECT_LT(r.errors.ate_yaw_max_deg, 0.3);
  // The drive comes back to its start: the pose graph found and accepted the loop.
  EXPECT_GE(r.counters.loops_accepted, 1);
  EXPECT_LE(r.counters.loops_accepted, r.counters.loop_attempts);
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

TEST(LocalizationFloor, FilterRemovesMirrorReturnsAndKeepsTheFloor) {
  // Synthetic: 100 floor points (z within the noise), 50 mirror returns well below, 30 walls.
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 100; ++i) pts.emplace_back(0.1f * i, 0.0f, 0.01f * static_cast<float>((i % 5) - 2));
  for (int i = 0; i < 50; ++i) pts.emplace_back(0.1f * i, 1.0f, -0.2f - 0.05f * i);
  for (int i = 0; i < 30; ++i) pts.emplace_back(5.0f, 0.1f * i, 0.5f + 0.1f * i);
  long removed = 0, floor = 0;
  const auto kept = localization::filterFloorReflections(pts, 0.0, 0.05, &removed, &floor);
  EXPECT_EQ(removed, 50);
  EXPECT_EQ(floor, 100);
  EXPECT_EQ(kept.size(), 130u);
  for (const auto& p : kept) EXPECT_GE(p.z(), -0.05f);

  // A polished floor in the simulated LiDAR: the localizer's filter removes (nearly) every mirror
  // return of the renderer and keeps the floor's own returns.
  const auto w = test::loadDataset("cell");
  auto spec = sim::ScanSpec::lidar(0.5, 1.4);
  spec.floor_mirror_fraction = 0.3;
  sensors::EmbreeLidar lidar(*w.mesh, spec, false, 7);
  sensors::RangeImage im;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(-5.0, -4.2, 1.0);
  lidar.render(pose, im);
  const long mirrored = static_cast<long>(lidar.lastMirrorReturns());
  ASSERT_GT(mirrored, 500);
  std::vector<Eigen::Vector3f> base;  // the LiDAR is 1 m above the base origin, axes aligned
  for (int r = 0; r < im.rows; ++r)
    for (int c = 0; c < im.cols; ++c) {
      const float d = im.range_m[static_cast<std::size_t>(r) * im.cols + c];
      if (d > 0) base.push_back(im.direction(r, c) * d + Eigen::Vector3f(0, 0, 1));
    }
  localization::filterFloorReflections(base, 0.0, 0.05, &removed, &floor);
  std::printf("mirror returns rendered %ld, removed %ld, floor returns kept %ld\n", mirrored, removed, floor);
  EXPECT_LE(removed, mirrored);
  EXPECT_GE(removed, mirrored * 9 / 10);  // a mirrored ray that ends on a wall's foot stays within the tolerance
  EXPECT_GT(floor, 1000);
  // Without the polished floor, nothing is removed.
  spec.floor_mirror_fraction = 0.0;
  sensors::EmbreeLidar matt(*w.mesh, spec, false, 7);
  matt.render(pose, im);
  base.clear();
  for (int r = 0; r < im.rows; ++r)
    for (int c = 0; c < im.cols; ++c) {
      const float d = im.range_m[static_cast<std::size_t>(r) * im.cols + c];
      if (d > 0) base.push_back(im.direction(r, c) * d + Eigen::Vector3f(0, 0, 1));
    }
  localization::filterFloorReflections(base, 0.0, 0.05, &removed, &floor);
  EXPECT_EQ(removed, 0);
}

namespace {

/// A synthetic range image (LiDAR frame, 64 rows over -30..30 deg, 720 columns): a vertical wall
/// 4 m ahead (azimuths within 40 deg of +x) and a horizontal table top 0.4 m below the LiDAR
/// (within 40 deg of -x, from 1.2 m to 8 m behind it); no return elsewhere. Counts the returns of each that lie in
/// the planar ICP's band.
sensors::RangeImage wallAndTable(const localization::LocalizerConfig& cfg, long& wall_in_band, long& table_in_band) {
  sensors::RangeImage im;
  im.utime = 1'000'000;
  im.rows = 64;
  im.cols = 720;
  im.min_range_m = 0.1f;
  im.max_range_m = 50.0f;
  for (int r = 0; r < im.rows; ++r) im.elevation_rad.push_back(static_cast<float>((-30.0 + 60.0 * r / (im.rows - 1)) * M_PI / 180.0));
  im.range_m.assign(static_cast<std::size_t>(im.rows) * im.cols, std::nanf(""));
  const double h = cfg.base_T_lidar.translation().z();
  wall_in_band = table_in_band = 0;
  for (int r = 0; r < im.rows; ++r)
    for (int c = 0; c < im.cols; ++c) {
      const Eigen::Vector3d d = im.direction(r, c).cast<double>();
      double range = std::nan("");
      bool wall = false;
      if (d.x() > std::cos(40.0 * M_PI / 180.0) * d.head<2>().norm()) {
        range = 4.0 / d.x();
        wall = true;
      } else if (-d.x() > std::cos(40.0 * M_PI / 180.0) * d.head<2>().norm() && d.z() < -1e-3) {
        range = -0.4 / d.z();
        const double reach = range * d.head<2>().norm();
        if (reach < 1.2 || reach > 8.0) range = std::nan("");
      }
      if (!std::isfinite(range)) continue;
      im.range_m[static_cast<std::size_t>(r) * im.cols + c] = static_cast<float>(range);
      const double z = h + range * d.z();
      if (range < cfg.min_range_m || range > cfg.max_range_m || z < cfg.band_min_z_m || z > cfg.band_max_z_m) continue;
      ++(wall ? wall_in_band : table_in_band);
    }
  return im;
}

}  // namespace

TEST(LocalizationScan, OnlyVerticalSurfacesFeedThePlanarIcp) {
  // A horizontal (or sloped) surface in the band projects to an area whose points move with the
  // viewpoint; a wall's column of returns projects to one point. The first are dropped.
  auto cfg = test::localizerConfig();
  long wall = 0, table = 0;
  const auto im = wallAndTable(cfg, wall, table);
  ASSERT_GT(wall, 1000);
  ASSERT_GT(table, 1000);
  Localizer loc(cfg, {}, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(loc.addLidar(im));
  const long dropped = loc.counters().band_points_not_vertical;
  std::printf("band returns: wall %ld, table %ld; dropped as not vertical %ld\n", wall, table, dropped);
  EXPECT_GE(dropped, table * 99 / 100);     // the table top (its nearest rows land 6.6 cm apart)
  EXPECT_LE(dropped, table + wall / 100);   // not the wall
  // Off (0): nothing is dropped.
  cfg.band_vertical_tolerance_m = 0.0;
  Localizer off(cfg, {}, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(off.addLidar(im));
  EXPECT_EQ(off.counters().band_points_not_vertical, 0);
  // A one-row (2D) laser gives no evidence: every return is kept.
  cfg.band_vertical_tolerance_m = 0.03;
  cfg.band_min_z_m = 0.9;
  cfg.band_max_z_m = 1.1;
  sensors::RangeImage row = im;
  row.rows = 1;
  row.elevation_rad = {0.0f};
  row.range_m.assign(static_cast<std::size_t>(row.cols), std::nanf(""));
  for (int c = 0; c < row.cols; ++c) {
    const Eigen::Vector3f d = row.direction(0, c);
    if (d.x() > 0.5f) row.range_m[static_cast<std::size_t>(c)] = 4.0f / d.x();
  }
  Localizer planar(cfg, {}, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(planar.addLidar(row));
  EXPECT_EQ(planar.counters().band_points_not_vertical, 0);
}

TEST(LocalizationDrive, PolishedFloorStillWithin2cm) {
  const auto w = test::loadDataset("cell");
  slamdrive::DriveConfig dc;
  dc.camera_hz = 0;
  const auto drive = slamdrive::simulateDrive({{-5.95, -4.45}, {4.8, -4.2}}, dc, {}, w.mesh.get());
  auto cfg = test::localizerConfig();
  auto spec = sim::ScanSpec::lidar(0.5, 1.4);
  spec.floor_mirror_fraction = 0.5;
  slamdrive::ScanRenderer ren(*w.mesh, spec, cfg.base_T_lidar, true, 3);
  Localizer loc(cfg, {}, drive.truth.front().pose);
  const auto r = slamdrive::runLocalizer(drive, ren, loc);
  EXPECT_GT(r.counters.floor_points_removed, 1000);
  EXPECT_GT(r.counters.floor_points_kept, 1000);
  EXPECT_LT(r.errors.ate_xy_max_m, 0.02);
  for (const auto& p : loc.mapPoints()) EXPECT_GE(p.z(), -0.05f);
}

namespace {

localization::OdometrySample odoAt(std::int64_t t, double x, double y = 0, double yaw = 0) {
  localization::OdometrySample o;
  o.utime = t;
  o.x_m = x;
  o.y_m = y;
  o.yaw_rad = yaw;
  o.v_mps = 1.0;
  return o;
}

/// A detection of `m` from a base at (x, y, yaw) with the default camera mount, noise-free.
localization::MarkerObservation detect(const localization::MapMarker& m, double x, double y, double yaw) {
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translation() = Eigen::Vector3d(x, y, 0);
  base.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();
  flip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  localization::MarkerObservation o;
  o.id = m.id;
  o.tag_in_camera = (base * slamdrive::defaultCameraMount()).inverse() * m.pose_world * flip;
  o.reprojection_error_px = 0.3;
  return o;
}

localization::MapMarker wallMarker(int id, double x, double y, double yaw_deg) {
  return {id, 0.16, render::wallMarkerPose(x, y, 1.2, yaw_deg)};
}

}  // namespace

TEST(LocalizationMarkers, OneMarkerPullsADriftedEstimateBackAndShrinksItsCovariance) {
  // Odometry only (no LiDAR): 10 m straight ahead with a 5 % scale error; then a tag ahead.
  const auto tag = wallMarker(4, 14.0, 0.5, 180.0);
  Localizer loc(test::localizerConfig(), {tag}, Eigen::Isometry3d::Identity());
  for (int k = 0; k <= 100; ++k) loc.addOdometry(odoAt(1'000'000 + k * 100'000, 0.1 * k * 1.05));
  const auto before = loc.estimate();
  const double true_x = 10.0;
  EXPECT_NEAR(before.x_m - true_x, 0.5, 1e-6);
  loc.addMarkers(11'000'000, {detect(tag, true_x, 0.0, 0.0)});
  const auto after = loc.estimate();
  EXPECT_EQ(loc.counters().markers_accepted, 1);
  EXPECT_EQ(after.source, "marker");
  std::printf("drifted x error %.3f m (sigma %.3f) -> %.3f m (sigma %.3f)\n", before.x_m - true_x, std::sqrt(before.covariance(0, 0)),
              after.x_m - true_x, std::sqrt(after.covariance(0, 0)));
  EXPECT_LT(std::abs(after.x_m - true_x), 0.05);
  EXPECT_LT(std::abs(after.y_m), 0.05);
  EXPECT_LT(after.covariance(0, 0), 0.1 * before.covariance(0, 0));
  EXPECT_LT(after.covariance.trace(), before.covariance.trace());
}

TEST(LocalizationRejections, UnknownIdJumpNanOutOfOrderAndRepeatedAreCounted) {
  const auto tag = wallMarker(1, 3.0, 0.0, 180.0);
  Localizer loc(test::localizerConfig(), {tag}, Eigen::Isometry3d::Identity());
  loc.addOdometry(odoAt(1'000'000, 0.0));
  loc.addOdometry(odoAt(1'100'000, 0.1));
  loc.addOdometry(odoAt(1'100'000, 0.1));                 // repeated
  loc.addOdometry(odoAt(1'050'000, 0.05));                // out of order
  loc.addOdometry(odoAt(1'200'000, std::nan("")));        // NaN
  loc.addOdometry(odoAt(1'200'000, 50.0));                // 49.9 m in 0.1 s: a jump
  loc.addOdometry(odoAt(1'300'000, 0.3));
  const auto c1 = loc.counters();
  EXPECT_EQ(c1.rejected_repeated, 1);
  EXPECT_EQ(c1.rejected_out_of_order, 1);
  EXPECT_EQ(c1.rejected_nan, 1);
  EXPECT_EQ(c1.rejected_odometry_jump, 1);
  EXPECT_EQ(c1.odometry_used, 3);
  EXPECT_NEAR(loc.estimate().x_m, 0.3, 1e-9);
  const auto e0 = loc.estimate();
  auto unknown = detect(tag, 0.3, 0, 0);
  unknown.id = 99;
  auto jump = detect(tag, 0.3 + 2.0, 0, 0);                 // says the base is 2 m ahead
  auto blurred = detect(tag, 0.3, 0, 0);
  blurred.reprojection_error_px = 9.0;
  const auto far = wallMarker(1, 3.0, 0.0, 180.0);
  auto too_far = detect(far, 0.3, 0, 0);
  too_far.tag_in_camera.translation() *= 5.0;              // 13 m away
  auto nan_tag = detect(tag, 0.3, 0, 0);
  nan_tag.tag_in_camera.translation().x() = std::nan("");
  loc.addMarkers(1'300'000, {unknown, jump, blurred, too_far, nan_tag});
  const auto c2 = loc.counters();
  EXPECT_EQ(c2.markers_unknown_id, 1);
  EXPECT_EQ(c2.markers_jump, 1);
  EXPECT_EQ(c2.markers_reprojection, 1);
  EXPECT_GE(c2.markers_distance + c2.markers_pose_error, 1);
  EXPECT_EQ(c2.rejected_nan, 2);
  EXPECT_EQ(c2.markers_accepted, 0);
  EXPECT_NEAR(loc.estimate().x_m, e0.x_m, 1e-9);            // no jump
  loc.addMarkers(1'200'000, {detect(tag, 0.3, 0, 0)});     // older than the state
  EXPECT_EQ(loc.counters().rejected_out_of_order, 2);

  // Range images: malformed, all-NaN, out of order, repeated.
  const auto w = test::loadDataset("cell");
  sensors::EmbreeLidar lidar(*w.mesh, sim::ScanSpec::lidar(1.0, 2.0), false, 1);
  sensors::RangeImage im;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(-5.0, -4.2, 1.0);
  lidar.render(pose, im);
  Localizer l2(test::localizerConfig(), {}, pose * Eigen::Translation3d(0, 0, -1.0));
  im.utime = 2'000'000;
  EXPECT_TRUE(l2.addLidar(im));
  EXPECT_FALSE(l2.addLidar(im));  // repeated
  auto older = im;
  older.utime = 1'900'000;
  EXPECT_FALSE(l2.addLidar(older));
  auto nan_scan = im;
  nan_scan.utime = 2'100'000;
  for (auto& r : nan_scan.range_m) r = std::nan("");
  EXPECT_FALSE(l2.addLidar(nan_scan));
  auto bad = im;
  bad.utime = 2'200'000;
  bad.range_m.resize(10);
  EXPECT_FALSE(l2.addLidar(bad));
  const auto c3 = l2.counters();
  EXPECT_EQ(c3.rejected_repeated, 1);
  EXPECT_EQ(c3.rejected_out_of_order, 1);
  EXPECT_EQ(c3.rejected_nan, 1);
  EXPECT_EQ(c3.rejected_malformed, 1);
  EXPECT_EQ(c3.lidar_used, 1);
  EXPECT_NEAR(l2.estimate().x_m, -5.0, 1e-9);
}

TEST(LocalizationTruth, NeverReadsSensorPoseWorld) {
  const auto w = test::loadDataset("cell");
  slamdrive::DriveConfig dc;
  dc.camera_hz = 0;
  const auto drive = slamdrive::simulateDrive({{-5.95, -4.45}, {-1.0, -4.3}}, dc, {}, w.mesh.get());
  auto cfg = test::localizerConfig();
  auto run = [&](bool garbage) {
    slamdrive::ScanRenderer ren(*w.mesh, sim::ScanSpec::lidar(1.0, 2.0), cfg.base_T_lidar, true, 3);
    Localizer loc(cfg, {}, drive.truth.front().pose);
    slamdrive::RunOptions opt;
    if (garbage)
      opt.tamper = [](sensors::RangeImage& s) {
        s.sensor_pose_world = Eigen::Isometry3d::Identity();
        s.sensor_pose_world.translation() = Eigen::Vector3d(123.0, -456.0, std::nan(""));
      };
    return slamdrive::runLocalizer(drive, ren, loc, opt);
  };
  const auto a = run(false), b = run(true);
  ASSERT_EQ(a.estimate.size(), b.estimate.size());
  ASSERT_GT(a.estimate.size(), 20u);
  for (std::size_t i = 0; i < a.estimate.size(); ++i)
    EXPECT_TRUE(a.estimate[i].pose.isApprox(b.estimate[i].pose, 0.0)) << i;
  EXPECT_LT(a.errors.ate_xy_max_m, 0.05);  // and it localized
}
