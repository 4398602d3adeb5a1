#include "ess/sensors/embree_lidar.hpp"

#include "ess/raycast/scanner_model.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace ess::sensors {

EmbreeLidar::EmbreeLidar(const sim::MeshScene& scene, sim::ScanSpec spec, bool noise, std::uint64_t seed)
    : scene_(scene), spec_(std::move(spec)), noise_(noise), rng_(seed), mirror_rng_(seed ^ 0x9E3779B97F4A7C15ull) {
  if (spec_.model.h_fov_deg != 360.0) throw std::invalid_argument("EmbreeLidar: the LiDAR must cover 360 deg");
  dirs_ = raycast::directionSet(spec_.model);
  cols_ = static_cast<int>(std::ceil(spec_.model.h_fov_deg / spec_.model.h_res_deg - 1e-6));
  rows_ = static_cast<int>(dirs_.size()) / cols_;
  elev_.resize(static_cast<std::size_t>(rows_));
  for (int r = 0; r < rows_; ++r) elev_[static_cast<std::size_t>(r)] = std::asin(std::clamp(dirs_[static_cast<std::size_t>(r) * cols_].z(), -1.0f, 1.0f));
  range_.resize(dirs_.size());
}

void EmbreeLidar::render(const Eigen::Isometry3d& pose, RangeImage& out) {
  scene_.intersectFan(pose.translation(), pose.linear(), dirs_.data(), dirs_.size(), 0.0, spec_.model.max_range_m, range_.data(), nullptr);
  out.sensor = spec_.model.name;
  out.sensor_pose_world = pose;
  out.min_range_m = static_cast<float>(spec_.model.min_range_m);
  out.max_range_m = static_cast<float>(spec_.model.max_range_m);
  out.azimuth0_rad = static_cast<float>(-0.5 * spec_.model.h_fov_deg * M_PI / 180.0);
  out.rows = rows_;
  out.cols = cols_;
  out.elevation_rad = elev_;
  out.range_m.resize(range_.size());
  last_mirror_ = 0;
  if (spec_.floor_mirror_fraction > 0.0) {
    // A polished floor (Sec. 5.2): a ray that hits the floor (z = 0) goes on mirrored with the
    // given probability; the sensor measures the whole path, a point below the floor.
    const Eigen::Matrix3d R = pose.linear();
    const Eigen::Vector3d o = pose.translation();
    for (std::size_t i = 0; i < range_.size(); ++i) {
      const double d = range_[i];
      if (!std::isfinite(d)) continue;
      const Eigen::Vector3d dir = (R * dirs_[i].cast<double>()).normalized();
      if (dir.z() >= 0.0) continue;
      const Eigen::Vector3d hit = o + dir * d;
      if (std::abs(hit.z()) > 1e-3) continue;
      if (mirror_rng_.uniform() >= spec_.floor_mirror_fraction) continue;
      const Eigen::Vector3d mdir(dir.x(), dir.y(), -dir.z());
      const sim::Hit h = scene_.intersect(hit, mdir, 1e-4, spec_.model.max_range_m);
      range_[i] = h.hit ? d + h.range_m : std::numeric_limits<double>::infinity();
      if (h.hit) ++last_mirror_;
    }
  }
  for (std::size_t i = 0; i < range_.size(); ++i) {
    double d = range_[i];
    if (!std::isfinite(d) || d < spec_.model.min_range_m || d > spec_.model.max_range_m) {
      out.range_m[i] = 0.0f;
      continue;
    }
    if (noise_) d += spec_.noise.sigmaM(d) * rng_.normal();
    out.range_m[i] = static_cast<float>(d);
  }
}

}  // namespace ess::sensors
