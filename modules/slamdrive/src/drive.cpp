#include "ess/slamdrive/drive.hpp"

#include "ess/common/rng.hpp"

#include <algorithm>
#include <cmath>

namespace ess::slamdrive {
namespace {

constexpr double kRad = M_PI / 180.0;
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Eigen::Isometry3d planar(double x, double y, double yaw) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(x, y, 0.0);
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return p;
}

Eigen::Matrix3d smallRotation(Rng& rng, double sigma_rad) {
  const Eigen::Vector3d w(rng.normal() * sigma_rad, rng.normal() * sigma_rad, rng.normal() * sigma_rad);
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

Eigen::Isometry3d Drive::truthAt(std::int64_t utime) const {
  if (truth.empty()) return Eigen::Isometry3d::Identity();
  const double t = static_cast<double>(utime) * 1e-6;
  auto it = std::lower_bound(truth.begin(), truth.end(), t, [](const localization::StampedPose& p, double tt) { return p.t_s < tt; });
  if (it == truth.begin()) return truth.front().pose;
  if (it == truth.end()) return truth.back().pose;
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double f = (t - a.t_s) / std::max(1e-12, b.t_s - a.t_s);
  const double ya = std::atan2(a.pose.linear()(1, 0), a.pose.linear()(0, 0));
  const double yb = std::atan2(b.pose.linear()(1, 0), b.pose.linear()(0, 0));
  const Eigen::Vector3d p = a.pose.translation() + f * (b.pose.translation() - a.pose.translation());
  return planar(p.x(), p.y(), ya + f * wrap(yb - ya));
}

Eigen::Isometry3d defaultCameraMount() {
  // Camera axes (x right, y down, z forward) in the base frame (x forward, y left, z up).
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(1, 0, 0);
  Eigen::Isometry3d c = Eigen::Isometry3d::Identity();
  c.linear() = R;
  c.translation() = Eigen::Vector3d(0.3, 0.0, 0.6);
  return c;
}

Drive simulateDrive(const std::vector<Eigen::Vector2d>& wp, const DriveConfig& cfg,
                    const std::vector<localization::MapMarker>& markers, const sim::MeshScene* scene) {
  Drive d;
  if (wp.size() < 2) return d;
  const double dt = 1.0 / cfg.odom_hz;
  const std::int64_t dt_us = static_cast<std::int64_t>(std::llround(1e6 * dt));
  const int scan_every = std::max(1, static_cast<int>(std::lround(cfg.odom_hz / cfg.lidar_hz)));
  const int cam_every = cfg.camera_hz > 0 ? std::max(1, static_cast<int>(std::lround(cfg.odom_hz / cfg.camera_hz))) : 0;
  Rng rng(cfg.seed);
  Rng cam_rng(cfg.seed * 7919 + 17);
  Eigen::Vector2d pos = wp[0];
  double yaw = std::atan2(wp[1].y() - wp[0].y(), wp[1].x() - wp[0].x());
  std::size_t seg = 1;
  bool turning = false;
  double ox = 0, oy = 0, oyaw = 0;  // odometry frame: starts at 0
  Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();
  flip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (long k = 0;; ++k) {
    const std::int64_t t = cfg.start_utime + k * dt_us;
    double v = 0, w = 0;
    bool done = false;
    if (k > 0) {
      // Advance the truth by one step.
      double left = dt;
      while (left > 1e-12 && !done) {
        const Eigen::Vector2d goal = wp[seg];
        const Eigen::Vector2d to = goal - pos;
        const double heading = std::atan2(to.y(), to.x());
        if (to.norm() < 1e-9) {
          if (++seg >= wp.size()) done = true;
          turning = true;
          continue;
        }
        const double dyaw = wrap(heading - yaw);
        if (turning && std::abs(dyaw) > 1e-9) {
          const double step = std::min(std::abs(dyaw), cfg.turn_radps * left);
          yaw = wrap(yaw + std::copysign(step, dyaw));
          w += std::copysign(step, dyaw) / dt;
          left -= step / cfg.turn_radps;
          continue;
        }
        turning = false;
        const double step = std::min(to.norm(), cfg.speed_mps * left);
        pos += to.normalized() * step;
        v += step / dt;
        left -= step / cfg.speed_mps;
      }
      if (done && v == 0 && w == 0) break;
      // The wheel odometry measures v and w with systematic errors and noise.
      const bool moving = v != 0 || w != 0;
      const double vm = moving ? v * (1.0 + cfg.odom_scale_error) * (1.0 + cfg.odom_noise_v * rng.normal()) : 0.0;
      const double wm = moving ? w * (1.0 + cfg.odom_yaw_scale_error) + (cfg.odom_yaw_bias_degps + cfg.odom_noise_w_degps * rng.normal()) * kRad : 0.0;
      const double mid = oyaw + 0.5 * wm * dt;
      ox += vm * dt * std::cos(mid);
      oy += vm * dt * std::sin(mid);
      oyaw = wrap(oyaw + wm * dt);
      localization::OdometrySample o;
      o.utime = t;
      o.x_m = ox;
      o.y_m = oy;
      o.yaw_rad = oyaw;
      o.v_mps = vm;
      o.w_radps = wm;
      d.odometry.push_back(o);
      d.length_m += v * dt;
    } else {
      localization::OdometrySample o;
      o.utime = t;
      d.odometry.push_back(o);
    }
    const Eigen::Isometry3d T = planar(pos.x(), pos.y(), yaw);
    d.truth.push_back({static_cast<double>(t) * 1e-6, T});
    if (k % scan_every == 0) {
      d.scan_utimes.push_back(t);
      d.scan_truth.push_back(T);
    }
    if (cam_every > 0 && k % cam_every == 0 && !markers.empty()) {
      CameraFrame f;
      f.utime = t;
      const Eigen::Isometry3d cam = T * cfg.base_T_camera;
      const Eigen::Isometry3d cam_inv = cam.inverse();
      for (const auto& m : markers) {
        const Eigen::Vector3d pc = cam_inv * m.pose_world.translation();
        const double dist = pc.norm();
        if (pc.z() < 0.2 || dist > cfg.camera_max_range_m) continue;
        if (std::abs(std::atan2(pc.x(), pc.z())) > 0.5 * cfg.camera_hfov_deg * kRad) continue;
        if (std::abs(std::atan2(pc.y(), pc.z())) > 0.5 * cfg.camera_vfov_deg * kRad) continue;
        const Eigen::Vector3d to_cam = (cam.translation() - m.pose_world.translation()).normalized();
        if (to_cam.dot(m.pose_world.linear().col(2)) < std::cos(cfg.camera_max_incidence_deg * kRad)) continue;
        if (scene) {
          const Eigen::Vector3d dir = m.pose_world.translation() - cam.translation();
          const sim::Hit h = scene->intersect(cam.translation(), dir, 0.05, dist);
          if (h.hit && h.range_m < dist - 0.05) continue;  // occluded
        }
        localization::MarkerObservation ob;
        ob.id = m.id;
        Eigen::Isometry3d tc = cam_inv * m.pose_world * flip;
        const double s = cfg.tag_sigma_m * std::max(1.0, dist);
        tc.translation() += Eigen::Vector3d(cam_rng.normal() * s, cam_rng.normal() * s, cam_rng.normal() * s);
        tc.linear() = smallRotation(cam_rng, cfg.tag_sigma_deg * kRad) * tc.linear();
        ob.tag_in_camera = tc;
        ob.reprojection_error_px = 0.3;
        ob.decision_margin = 80.0;
        f.detections.push_back(ob);
      }
      d.camera.push_back(std::move(f));
    }
    if (done) break;
  }
  return d;
}

ScanRenderer::ScanRenderer(const sim::MeshScene& scene, const sim::ScanSpec& spec, const Eigen::Isometry3d& base_T_lidar,
                           bool noise, std::uint64_t seed)
    : lidar_(scene, spec, noise, seed), base_T_lidar_(base_T_lidar) {}

void ScanRenderer::render(const Drive& drive, std::size_t i, sensors::RangeImage& out) {
  lidar_.render(drive.scan_truth[i] * base_T_lidar_, out);
  out.utime = drive.scan_utimes[i];
  out.seq = static_cast<std::int64_t>(i);
}

RunResult runLocalizer(const Drive& drive, ScanRenderer& renderer, localization::Localizer& loc, const RunOptions& opt) {
  RunResult r;
  std::size_t si = 0, ci = 0;
  sensors::RangeImage scan;
  const Eigen::Isometry3d T0 = drive.truth.empty() ? Eigen::Isometry3d::Identity() : drive.truth.front().pose;
  auto odoPose = [](const localization::OdometrySample& o) { return planar(o.x_m, o.y_m, o.yaw_rad); };
  const Eigen::Isometry3d O0inv = drive.odometry.empty() ? Eigen::Isometry3d::Identity() : odoPose(drive.odometry.front()).inverse();
  for (std::size_t k = 0; k < drive.odometry.size(); ++k) {
    const auto& o = drive.odometry[k];
    loc.addOdometry(o);
    bool scanned = false;
    while (si < drive.scan_utimes.size() && drive.scan_utimes[si] <= o.utime) {
      renderer.render(drive, si, scan);
      if (opt.tamper) opt.tamper(scan);
      if (opt.before_scan) opt.before_scan(si);
      loc.addLidar(scan);
      const auto e = loc.estimate();
      if (opt.after_scan) opt.after_scan(si, e);
      scanned = true;
      ++si;
    }
    while (ci < drive.camera.size() && drive.camera[ci].utime <= o.utime) {
      if (opt.use_markers) loc.addMarkers(drive.camera[ci].utime, drive.camera[ci].detections);
      ++ci;
    }
    if (scanned) {
      const double t = static_cast<double>(o.utime) * 1e-6;
      r.estimate.push_back({t, loc.estimate().pose});
      r.truth.push_back({t, drive.truthAt(o.utime)});
      r.odometry_only.push_back({t, T0 * O0inv * odoPose(o)});
    }
  }
  r.counters = loc.counters();
  r.degenerate_scans = r.counters.degenerate_scans;
  r.errors = localization::compareTrajectories(r.estimate, r.truth);
  r.odometry_errors = localization::compareTrajectories(r.odometry_only, r.truth);
  return r;
}

}  // namespace ess::slamdrive
