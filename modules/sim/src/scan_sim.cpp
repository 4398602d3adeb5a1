#include "ess/sim/scan_sim.hpp"

#include "ess/common/rng.hpp"
#include "mesh_scene_impl.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ess::sim {

namespace {
// RangeNoise::sigmaM with its slope and upper clamp computed once (simulateScan's loop calls it
// per kept point).
class SigmaOfRange {
 public:
  explicit SigmaOfRange(const RangeNoise& n)
      : n_(n),
        slope_(n.far_range_m != n.near_range_m ? (n.far_sigma_m - n.near_sigma_m) / (n.far_range_m - n.near_range_m) : 0.0),
        hi_(n.max_sigma_m > 0.0 ? n.max_sigma_m : std::numeric_limits<double>::infinity()) {}
  double operator()(double range_m) const {
    return std::max(std::min(std::max(n_.near_sigma_m + slope_ * (range_m - n_.near_range_m), n_.min_sigma_m), hi_), 0.0);
  }

 private:
  const RangeNoise& n_;
  double slope_, hi_;
};
}  // namespace

double RangeNoise::sigmaM(double range_m) const { return SigmaOfRange(*this)(range_m); }

RangeNoise RangeNoise::terrestrialBlk360() {
  RangeNoise n;
  n.near_range_m = 0.0;
  n.near_sigma_m = 0.0;
  n.far_range_m = 10.0;
  n.far_sigma_m = 0.004;
  n.min_sigma_m = 0.001;
  n.max_sigma_m = 0.0;
  return n;
}

RangeNoise RangeNoise::lidarOs0() {
  RangeNoise n;
  n.near_range_m = 1.0;
  n.near_sigma_m = 0.015;
  n.far_range_m = 50.0;
  n.far_sigma_m = 0.05;
  n.min_sigma_m = 0.015;
  n.max_sigma_m = 0.05;
  return n;
}

ScanSpec ScanSpec::terrestrial(double res_deg, double height_m) {
  return ScanSpec{raycast::ScannerModel::terrestrial(res_deg, height_m), RangeNoise::terrestrialBlk360(), ScanEffects::none()};
}

ScanSpec ScanSpec::lidar(double h_res_deg, double v_res_deg, double height_m) {
  return ScanSpec{raycast::ScannerModel::lidar(h_res_deg, v_res_deg, height_m), RangeNoise::lidarOs0(), ScanEffects::none()};
}

ScanSpec ScanSpec::os0_128(double height_m) {
  ScanSpec s = lidar(360.0 / 2048.0, 90.0 / 127.0, height_m);
  s.model.name = "os0-128";
  return s;
}

Eigen::Isometry3d ScanSpec::sensorPose(double x_m, double y_m, double yaw_rad) const {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(x_m, y_m, model.sensor_height_m);
  return p;
}

AngComb angComb(int index, double sensor_height_m) {
  // Thesis Tab. 4.4, "Angular res. (hor./ver.)": ter. scanner 0.1/0.1, 0.1/0.1, 0.2/0.7 deg;
  // LiDAR 0.2/0.7, 1/1, 1/1 deg for Ang comb 0, 1, 2.
  struct Row { double th, tv, lh, lv; };
  static constexpr Row kTable[3] = {{0.1, 0.1, 0.2, 0.7}, {0.1, 0.1, 1.0, 1.0}, {0.2, 0.7, 1.0, 1.0}};
  if (index < 0 || index > 2)
    throw std::invalid_argument("angComb: index " + std::to_string(index) + " is not 0, 1 or 2 (Tab. 4.4)");
  const Row& r = kTable[index];
  AngComb c;
  c.index = index;
  c.terrestrial = ScanSpec::terrestrial(r.th, sensor_height_m);
  c.terrestrial.model.v_res_deg = r.tv;
  c.lidar = ScanSpec::lidar(r.lh, r.lv, sensor_height_m);
  return c;
}

SimulatedScan simulateScan(const MeshScene& scene, const ScanSpec& spec, const Eigen::Isometry3d& sensor_pose_world,
                           std::uint64_t seed) {
  return simulateScan(scene, spec, raycast::directionSet(spec.model), sensor_pose_world, seed);
}

SimulatedScan simulateScan(const MeshScene& scene, const ScanSpec& spec,
                           const std::vector<Eigen::Vector3f>& directions_sensor,
                           const Eigen::Isometry3d& sensor_pose_world, std::uint64_t seed) {
  SimulatedScan s;
  simulateScan(scene, spec, directions_sensor, sensor_pose_world, seed, s);
  return s;
}

void simulateScan(const MeshScene& scene, const ScanSpec& spec, const std::vector<Eigen::Vector3f>& directions_sensor,
                  const Eigen::Isometry3d& sensor_pose_world, std::uint64_t seed, SimulatedScan& s) {
  spec.model.checkValid();
  if (directions_sensor.size() > 0xFFFFFFFFu) throw std::invalid_argument("simulateScan: too many directions");
  const ScanEffects& fx = spec.effects;
  s.sensor_pose_world = sensor_pose_world;
  s.num_rays = directions_sensor.size();
  const Eigen::Vector3d o = sensor_pose_world.translation();
  const Eigen::Matrix3d R = sensor_pose_world.linear();
  const double r_min = spec.model.min_range_m, r_max = spec.model.max_range_m;
  const bool noisy = !spec.noise.isZero();
  const double ang_sigma = fx.angular_sigma_deg * M_PI / 180.0;
  const double cos_max_inc = fx.max_incidence_deg >= 90.0 ? -1.0 : std::cos(fx.max_incidence_deg * M_PI / 180.0);
  Rng rng(seed);                                   // range noise: one normal per kept point
  Rng ang_rng(seed ^ 0x9E3779B97F4A7C15ULL);      // pointing error: two normals per ray
  Rng mix_rng(seed ^ 0xC2B2AE3D27D4EB4FULL);      // mixed pixels
  const auto& planes = scene.impl().planes;
  // The nominal directions of the packet being traced (traceFan asks for 16 beams, then reports
  // their 16 rays), so that each is normalised once.
  Eigen::Vector3d nominal[16];
  // The beam: the nominal direction, off by the pointing error when there is one. One square root
  // and one division per unit vector (a rotation keeps a unit vector unit).
  auto beam = [&](std::size_t i) -> Eigen::Vector3d {
    const Eigen::Vector3d d = directions_sensor[i].cast<double>();
    const double z = d.squaredNorm();
    const Eigen::Vector3d dn = z > 0.0 ? Eigen::Vector3d(d * (1.0 / std::sqrt(z))) : d;
    nominal[i & 15] = dn;
    if (ang_sigma <= 0.0) return R * dn;
    // e1, e2, dn orthonormal: |dn + a e1 + b e2| = sqrt(1 + a^2 + b^2).
    const Eigen::Vector3d c = std::abs(dn.z()) < 0.9 ? dn.cross(Eigen::Vector3d::UnitZ()) : dn.cross(Eigen::Vector3d::UnitX());
    const Eigen::Vector3d e1 = c * (1.0 / std::sqrt(c.squaredNorm()));
    const Eigen::Vector3d e2 = dn.cross(e1);
    const double a = ang_sigma * ang_rng.normalZiggurat(), b = ang_sigma * ang_rng.normalZiggurat();
    const double q = a * a + b * b;
    // 1 / sqrt(1 + q) by its series while the next term is below 1e-16 (q < 1e-5: errors below
    // 0.18 deg), else by the root.
    const double inv = q < 1e-5 ? 1.0 - q * (0.5 - 0.375 * q) : 1.0 / std::sqrt(1.0 + q);
    return R * ((dn + a * e1 + b * e2) * inv);
  };
  // Per kept point: the range noise's sigma, and the reflectivity of the face's label (the
  // shell, the objects, the dark objects: a search only when there are dark objects).
  const SigmaOfRange sigma_of(spec.noise);
  const bool any_dark = !fx.dark_objects.empty();
  // The outputs, written by index into buffers of the scan's ray count (a kept buffer is not
  // cleared: the elements below its size are overwritten), then cut to the points kept.
  s.points_sensor.resize(s.num_rays);
  s.labels.resize(s.num_rays);
  s.intensity.resize(s.num_rays);
  s.ray_index.resize(s.num_rays);
  Eigen::Vector3f* out_p = s.points_sensor.data();
  std::int32_t* out_l = s.labels.data();
  std::uint8_t* out_i = s.intensity.data();
  std::uint32_t* out_r = s.ray_index.data();
  std::size_t kept = 0;
  // tnear 0: the first surface is what the beam meets, measured or not.
  scene.impl().traceFan(o, directions_sensor.size(), 0.0, r_max, beam,
                        [&](std::size_t i, const Eigen::Vector3d& d, double r, std::uint32_t face, std::int32_t label) {
    if (!(r >= r_min && r <= r_max)) return;
    const double cos_inc = face < planes.size() ? std::abs(planes[face].head<3>().dot(d)) : 1.0;
    const double refl = label < 0 ? fx.reflectivity_shell : any_dark ? fx.reflectivityOf(label) : fx.reflectivity_objects;
    if (cos_inc < cos_max_inc) return;  // grazing: lost
    if (fx.min_signal > 0.0 && refl * cos_inc * std::min(1.0, 100.0 / (r * r)) < fx.min_signal) return;  // too dark / far
    double measured = r;
    if (noisy) measured += sigma_of(r) * rng.normalZiggurat();
    out_p[kept] = (nominal[i & 15] * measured).cast<float>();
    out_l[kept] = label;
    // 255 * reflectivity * cos(incidence), rounded half up, within [0, 255].
    out_i[kept] = static_cast<std::uint8_t>(std::clamp(255.0 * refl * cos_inc + 0.5, 0.0, 255.0));
    out_r[kept] = static_cast<std::uint32_t>(i);
    ++kept;
  });
  s.points_sensor.resize(kept);
  s.labels.resize(kept);
  s.intensity.resize(kept);
  s.ray_index.resize(kept);
  if (fx.mixed_pixel_probability > 0.0) {
    const std::size_t cols = gridColumns(spec.model);
    // The ranges as measured, before any mixing: point k is mixed only at steps k and k + 1, after
    // its range was read at step k (no buffer of all ranges: at 5 M points its fresh pages cost
    // more than the loop).
    double rb = s.points_sensor.empty() ? 0.0 : s.points_sensor[0].cast<double>().norm();
    for (std::size_t k = 1; k < s.points_sensor.size(); ++k) {
      const double ra = rb;
      rb = s.points_sensor[k].cast<double>().norm();
      const std::uint32_t a = s.ray_index[k - 1], b = s.ray_index[k];
      if (b != a + 1 || (cols > 0 && b % cols == 0)) continue;  // neighbours in one row only
      if (std::abs(ra - rb) <= fx.mixed_pixel_min_jump_m) continue;
      if (mix_rng.uniform() >= fx.mixed_pixel_probability) continue;
      const std::size_t far = ra > rb ? k - 1 : k;
      const double near_r = std::min(ra, rb), far_r = std::max(ra, rb);
      const double mixed = near_r + mix_rng.uniform() * (far_r - near_r);
      s.points_sensor[far] = (s.points_sensor[far].cast<double>() * (mixed / s.points_sensor[far].cast<double>().norm())).cast<float>();
    }
  }
  s.points_world.resize(s.points_sensor.size());
  for (std::size_t k = 0; k < s.points_sensor.size(); ++k)
    s.points_world[k] = (sensor_pose_world * s.points_sensor[k].cast<double>()).cast<float>();
}

double ScanEffects::reflectivityOf(std::int32_t label) const {
  if (label < 0) return reflectivity_shell;
  return std::find(dark_objects.begin(), dark_objects.end(), label) != dark_objects.end() ? dark_reflectivity
                                                                                           : reflectivity_objects;
}

ScanEffects ScanEffects::terrestrialBlk360() {
  ScanEffects e;
  e.angular_sigma_deg = 0.018;
  e.max_incidence_deg = 85.0;
  e.min_signal = 0.01;
  e.mixed_pixel_probability = 0.3;
  e.mixed_pixel_min_jump_m = 0.05;
  return e;
}

std::size_t gridColumns(const raycast::ScannerModel& model) {
  return static_cast<std::size_t>(std::ceil(model.h_fov_deg / model.h_res_deg - 1e-6));  // as raycast::directionSet
}

ScanGrid toGrid(const SimulatedScan& scan, const raycast::ScannerModel& model) {
  ScanGrid g;
  g.cols = gridColumns(model);
  if (g.cols == 0 || scan.num_rays % g.cols != 0)
    throw std::invalid_argument("toGrid: " + std::to_string(scan.num_rays) + " rays are not a grid of " + std::to_string(g.cols) + " columns");
  g.rows = scan.num_rays / g.cols;
  g.azimuth0_deg = -0.5 * model.h_fov_deg;
  g.azimuth_step_deg = model.h_res_deg;
  g.polar0_deg = model.polarRangeDeg().first;
  g.polar_step_deg = model.v_res_deg;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  g.points_sensor.assign(scan.num_rays, Eigen::Vector3f(nan, nan, nan));
  g.intensity.assign(scan.num_rays, 0);
  g.labels.assign(scan.num_rays, -2);
  for (std::size_t k = 0; k < scan.points_sensor.size(); ++k) {
    const std::uint32_t i = scan.ray_index[k];
    g.points_sensor[i] = scan.points_sensor[k];
    g.intensity[i] = scan.intensity[k];
    g.labels[i] = scan.labels[k];
  }
  return g;
}

}  // namespace ess::sim
