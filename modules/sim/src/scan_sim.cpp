#include "ess/sim/scan_sim.hpp"

#include "ess/common/rng.hpp"
#include "mesh_scene_impl.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ess::sim {

double RangeNoise::sigmaM(double range_m) const {
  double s = near_sigma_m;
  if (far_range_m != near_range_m)
    s = near_sigma_m + (far_sigma_m - near_sigma_m) * (range_m - near_range_m) / (far_range_m - near_range_m);
  s = std::max(s, min_sigma_m);
  if (max_sigma_m > 0.0) s = std::min(s, max_sigma_m);
  return std::max(s, 0.0);
}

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
  return ScanSpec{raycast::ScannerModel::terrestrial(res_deg, height_m), RangeNoise::terrestrialBlk360()};
}

ScanSpec ScanSpec::lidar(double h_res_deg, double v_res_deg, double height_m) {
  return ScanSpec{raycast::ScannerModel::lidar(h_res_deg, v_res_deg, height_m), RangeNoise::lidarOs0()};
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
  s.sensor_pose_world = sensor_pose_world;
  s.num_rays = directions_sensor.size();
  s.points_world.clear();
  s.labels.clear();
  s.ray_index.clear();
  s.points_world.reserve(s.num_rays);
  s.labels.reserve(s.num_rays);
  s.ray_index.reserve(s.num_rays);
  const Eigen::Vector3d o = sensor_pose_world.translation();
  const Eigen::Matrix3d R = sensor_pose_world.linear();
  const double r_min = spec.model.min_range_m, r_max = spec.model.max_range_m;
  const bool noisy = !spec.noise.isZero();
  Rng rng(seed);
  // tnear 0: the first surface is what the beam meets, measured or not.
  scene.impl().traceFan(
      o, directions_sensor.size(), 0.0, r_max,
      [&](std::size_t i) { return (R * directions_sensor[i].cast<double>()).normalized().eval(); },
      [&](std::size_t i, const Eigen::Vector3d& d, double r, std::uint32_t, std::int32_t label) {
        if (!(r >= r_min && r <= r_max)) return;
        const double measured = noisy ? r + spec.noise.sigmaM(r) * rng.normal() : r;
        s.points_world.push_back((o + d * measured).cast<float>());
        s.labels.push_back(label);
        s.ray_index.push_back(static_cast<std::uint32_t>(i));
      });
}

}  // namespace ess::sim
