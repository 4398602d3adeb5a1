#include "ess/pipeline/offline_robot.hpp"
#include <cstdio>
#include <filesystem>
#include "ess/common/log.hpp"
#include "ess/common/params.hpp"
#include "ess/common/rng.hpp"
#include "ess/io/scan_io.hpp"

#include "ess/nbs/coverage.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace ess::pipeline {

namespace {
// Adds the wall time of its scope to a profile field.
struct Timed {
  double& acc;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  explicit Timed(double& a) : acc(a) {}
  ~Timed() { acc += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};
// Scan noise seeds of ess-offline: per SP scan index (LiDAR 2k, terrestrial 2k + 1) and per scan
// while driving.
constexpr std::uint64_t kSeedStride = 1000003ULL;
constexpr std::uint64_t kDriveSeedOffset = 1000000ULL;
constexpr std::uint64_t kPoseErrorSeedOffset = 500000ULL;

// What io::snapToStored leaves of the returns (the file's grid, then each return along its cell's
// direction at its float range), computed on the returns alone: the same float arithmetic as the
// file's grid directions (io's GridDirs: sin/cos of the layout's angles in double, rounded to
// float; point = range * (sin(phi) cos(theta), sin(phi) sin(theta), cos(phi))). points_world
// follow from the pose. OfflineRobotFiles.NoFilesSameReturnsModelsAndScores compares both.
void snapAsStored(sim::SimulatedScan& s, const raycast::ScannerModel& m) {
  const std::size_t cols = sim::gridColumns(m);
  if (cols == 0 || s.num_rays % cols != 0)
    throw std::invalid_argument("snapAsStored: " + std::to_string(s.num_rays) + " rays are not a grid of " +
                                std::to_string(cols) + " columns");
  const std::size_t rows = s.num_rays / cols;
  constexpr double kDeg = M_PI / 180.0;
  const double az0 = -0.5 * m.h_fov_deg, az_step = m.h_res_deg, pol0 = m.polarRangeDeg().first, pol_step = m.v_res_deg;
  std::vector<float> sp(rows), cp(rows), ct(cols), st(cols);
  for (std::size_t r = 0; r < rows; ++r) {
    const double phi = (pol0 + static_cast<double>(r) * pol_step) * kDeg;
    sp[r] = static_cast<float>(std::sin(phi));
    cp[r] = static_cast<float>(std::cos(phi));
  }
  for (std::size_t c = 0; c < cols; ++c) {
    const double th = (az0 + static_cast<double>(c) * az_step) * kDeg;
    ct[c] = static_cast<float>(std::cos(th));
    st[c] = static_cast<float>(std::sin(th));
  }
  const Eigen::Isometry3d& pose = s.sensor_pose_world;
  for (std::size_t k = 0; k < s.points_sensor.size(); ++k) {
    const std::size_t i = s.ray_index[k], r = i / cols, c = i % cols;
    const float d = static_cast<float>(s.points_sensor[k].cast<double>().norm());
    s.points_sensor[k] = Eigen::Vector3f(d * (sp[r] * ct[c]), d * (sp[r] * st[c]), d * cp[r]);
    s.points_world[k] = (pose * s.points_sensor[k].cast<double>()).cast<float>();
  }
}
}  // namespace

Eigen::Isometry3d disturbedPose(const Eigen::Isometry3d& true_pose, const PoseErrorModel& e, std::uint64_t seed) {
  Rng rng(seed);
  const double k = M_PI / 180.0;
  const double dx = e.xy_m * rng.normal(), dy = e.xy_m * rng.normal(), dz = e.z_m * rng.normal();
  const double yaw = e.yaw_deg * k * rng.normal(), pitch = e.rollpitch_deg * k * rng.normal(),
               roll = e.rollpitch_deg * k * rng.normal();
  Eigen::Isometry3d p = true_pose;
  p.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix() *
               true_pose.linear();
  p.translation() += Eigen::Vector3d(dx, dy, dz);
  return p;
}

OfflineRobot::OfflineRobot(const sim::MeshScene& truth_mesh, const raycast::StateGrid& truth,
                           const sim::AngComb& scanners, std::uint64_t seed, double lidar_spacing_m,
                           PoseErrorModel pose_error)
    : mesh_(truth_mesh), truth_(truth), comb_(scanners), seed_(seed), lidar_spacing_m_(lidar_spacing_m),
      pose_error_(pose_error), ter_(truth.geometry()), lidar_dirs_(raycast::directionSet(comb_.lidar.model)),
      ter_dirs_(raycast::directionSet(comb_.terrestrial.model)) {
  ter_opt_.operator_filter = false;
  ter_opt_.eraser_period = 0;
  ter_opt_.max_range_m = comb_.terrestrial.model.max_range_m;
}

// The LiDAR also sees while the robot drives (10 Hz in the field): one scan every
// lidar_spacing_m of the leg, heading along it, integrated into the dynamic model.
void OfflineRobot::drive(const mission::Action& go, mission::MissionCore& core) {
  const auto& cells = go.path.cells;
  if (lidar_spacing_m_ > 0 && cells.size() >= 2) {
    double since = 0;
    for (std::size_t k = 1; k + 1 < cells.size(); ++k) {
      since += (cells[k] - cells[k - 1]).cast<double>().norm() * go.path.resolution_m;
      if (since < lidar_spacing_m_) continue;
      since = 0;
      const Eigen::Vector2d& xy = go.path.xy[k];
      const Eigen::Vector2d d = go.path.xy[k + 1] - go.path.xy[k - 1];
      const auto pose = comb_.lidar.sensorPose(xy.x(), xy.y(), std::atan2(d.y(), d.x()));
      ++drive_scans_;
      {
        Timed t(prof_.simulation_s);
        sim::simulateScan(mesh_, comb_.lidar, lidar_dirs_, pose, seed_ * kSeedStride + kDriveSeedOffset + 7 * drive_scans_,
                          lidar_scan_);
      }
      Timed t(prof_.integration_s);
      core.onLidarScan(pose, lidar_scan_.points_world);
    }
  }
  core.onGoalReached(go.xy);  // placed exactly
}

std::string offlineScanName(std::uint64_t index) {
  char name[64];
  std::snprintf(name, sizeof name, "scans/scan_%02llu.pcd", static_cast<unsigned long long>(index));
  return name;
}

bool OfflineRobot::readBack(std::uint64_t index, SpScans& s) {
  if (reuse_dir_.empty()) return false;
  const std::string path = reuse_dir_ + "/" + offlineScanName(index).substr(6);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  try {
    io::Scan f = io::readScan(path);
    io::ScanTruth t = io::readScanTruth(io::truthPathOf(path));
    const bool same_pose = (t.pose.translation() - s.terrestrial_pose.translation()).norm() < 1e-6 &&
                           (t.pose.linear() - s.terrestrial_pose.linear()).norm() < 1e-6;
    if (!same_pose) {
      log::warn("resume: ", path, " was taken at another pose; scanning again");
      return false;
    }
    if (t.rows != f.rows || t.cols != f.cols) throw std::runtime_error("the truth file's grid differs from the scan's");
    // The simulation's result as it was: the returns in grid order, at the true pose.
    sim::SimulatedScan& r = ter_scan_;
    r = sim::SimulatedScan{};
    r.sensor_pose_world = s.terrestrial_pose;
    r.num_rays = f.points.size();
    for (std::size_t i = 0; i < f.points.size(); ++i) {
      if (!f.hasReturn(i)) continue;
      r.points_sensor.push_back(f.points[i]);
      r.points_world.push_back((s.terrestrial_pose * f.points[i].cast<double>()).cast<float>());
      r.labels.push_back(t.labels[i]);
      r.intensity.push_back(f.intensity[i]);
      r.ray_index.push_back(static_cast<std::uint32_t>(i));
    }
    s.file = std::move(f);
    s.truth = std::move(t);
    log::info("resume: scan ", index, " read back from ", path);
    return true;
  } catch (const std::exception& e) {
    log::warn("resume: ", path, " does not read (", e.what(), "); scanning again");
    return false;
  }
}

OfflineRobot::SpScans OfflineRobot::scan(const mission::Action& at, mission::MissionCore& core) {
  const std::uint64_t index = core.scans().size() + 1;
  const auto lpose = comb_.lidar.sensorPose(at.xy.x(), at.xy.y(), at.yaw_rad);
  SpScans s;
  s.terrestrial_pose = comb_.terrestrial.sensorPose(at.xy.x(), at.xy.y(), at.yaw_rad);
  auto t_sim = std::make_unique<Timed>(prof_.simulation_s);
  const sim::SimulatedScan& lscan = lidar_scan_;
  sim::simulateScan(mesh_, comb_.lidar, lidar_dirs_, lpose, seed_ * kSeedStride + 2 * index, lidar_scan_);
  s.reused = readBack(index, s);
  sim::SimulatedScan& ter = ter_scan_;
  if (!s.reused) {
    sim::simulateScan(mesh_, comb_.terrestrial, ter_dirs_, s.terrestrial_pose, seed_ * kSeedStride + 2 * index + 1, ter);
  }
  if (!s.reused && !keep_files_) {
    snapAsStored(ter, comb_.terrestrial.model);
  } else if (!s.reused) {
    // The files: the grid in the scanner frame with the pose as the robot knows it, and the truth.
    sim::ScanGrid g = sim::toGrid(ter, comb_.terrestrial.model);
    s.file.rows = s.truth.rows = g.rows;
    s.file.cols = s.truth.cols = g.cols;
    s.file.points = std::move(g.points_sensor);
    s.file.intensity.assign(g.intensity.begin(), g.intensity.end());
    s.file.layout = {g.azimuth0_deg, g.azimuth_step_deg, g.polar0_deg, g.polar_step_deg};
    // The simulation continues with what the file holds (range x the cell's direction, float), so
    // that a mission resumed from its files (readBack) ends exactly as an uninterrupted one.
    io::snapToStored(s.file);
    for (std::size_t k = 0; k < ter.points_sensor.size(); ++k) {
      ter.points_sensor[k] = s.file.points[ter.ray_index[k]];
      ter.points_world[k] = (s.terrestrial_pose * ter.points_sensor[k].cast<double>()).cast<float>();
    }
    s.file.pose = disturbedPose(s.terrestrial_pose, pose_error_, seed_ * kSeedStride + kPoseErrorSeedOffset + index);
    s.file.pose_kind = io::PoseKind::Estimated;
    const auto& m = comb_.terrestrial.model;
    s.file.meta = {{"sensor", m.name},
                   {"h_res_deg", params::formatNumber(m.h_res_deg)},
                   {"v_res_deg", params::formatNumber(m.v_res_deg)},
                   {"index", std::to_string(index)}};
    s.truth.pose = s.terrestrial_pose;
    s.truth.labels = std::move(g.labels);
  }
  t_sim.reset();
  {
    Timed t(prof_.integration_s);
    core.onLidarScan(lpose, lscan.points_world);
    ter_.integrateScan(s.terrestrial_pose, ter.points_world, ter_opt_);
  }
  {
    Timed t(prof_.static_s);
    core.onTerrestrialScanDone();
  }

  const mission::ScanPosition& sp = core.scans().back();
  ScanRecord& r = s.record;
  r.index = sp.index;
  r.phase = mission::toString(sp.phase);
  r.xy = sp.xy;
  r.path_m = sp.path_m;
  r.gain = sp.gain;
  r.decision_s = sp.decision_s;
  r.part = sp.part;
  r.lidar_points = lscan.size();
  r.terrestrial_points = ter.size();
  Timed t_score(prof_.scoring_s);
  const auto ct = nbs::compareModels(truth_, ter_.grid());
  const auto cl = nbs::compareModels(truth_, core.dynamicModel());
  r.S_terrestrial = nbs::similarityS(ct);
  r.SM_terrestrial = nbs::similaritySM(ct);
  r.S_lidar = nbs::similarityS(cl);
  r.SM_lidar = nbs::similaritySM(cl);
  r.H_o_terrestrial = ct.H_o;
  r.M_f_terrestrial = ct.M_f;
  r.G_o = ct.G_o;
  return s;
}

}  // namespace ess::pipeline
