#include "ess/sensors/embree_lidar.hpp"

#include "ess/raycast/scanner_model.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::sensors {

EmbreeLidar::EmbreeLidar(const sim::MeshScene& scene, sim::ScanSpec spec, bool noise, std::uint64_t seed)
    : scene_(scene), spec_(std::move(spec)), noise_(noise), rng_(seed) {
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
