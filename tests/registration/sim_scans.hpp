#pragma once
// Simulated terrestrial scans for the registration tests: points in the scanner frame, the true
// pose (evaluation only) and an estimated pose disturbed by seeded normal errors.
#include "ess/common/rng.hpp"
#include "ess/registration/registration.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace ess::test {

struct PoseErrors {
  double xy_m = 0.05, z_m = 0.01, yaw_deg = 1.0, roll_pitch_deg = 0.05;
};

inline Eigen::Isometry3d disturb(const Eigen::Isometry3d& truth, const PoseErrors& e, Rng& rng) {
  const double d2r = M_PI / 180;
  Eigen::Isometry3d P = truth;
  P.translation() += Eigen::Vector3d(e.xy_m * rng.normal(), e.xy_m * rng.normal(), e.z_m * rng.normal());
  const Eigen::Matrix3d dR = (Eigen::AngleAxisd(e.yaw_deg * d2r * rng.normal(), Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(e.roll_pitch_deg * d2r * rng.normal(), Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(e.roll_pitch_deg * d2r * rng.normal(), Eigen::Vector3d::UnitX()))
                                 .toRotationMatrix();
  P.linear() = dR * truth.linear();
  return P;
}

struct SimScan {
  std::string name;
  Eigen::Isometry3d truth{Eigen::Isometry3d::Identity()};  ///< evaluation only
  Eigen::Isometry3d estimate{Eigen::Isometry3d::Identity()};
  std::vector<Eigen::Vector3f> points_scanner;
  std::vector<std::uint32_t> ray_index;  ///< of each point in the scanner's direction set
  std::size_t num_rays = 0;
};

/// One scan of `mesh` from the true pose, its points moved into the scanner frame.
inline SimScan simulate(const sim::MeshScene& mesh, const sim::ScanSpec& spec, const Eigen::Isometry3d& truth,
                        const Eigen::Isometry3d& estimate, std::uint64_t seed, const std::string& name) {
  const auto s = sim::simulateScan(mesh, spec, truth, seed);
  SimScan out{name, truth, estimate, {}, s.ray_index, s.num_rays};
  const Eigen::Isometry3f inv = truth.inverse().cast<float>();
  out.points_scanner.reserve(s.points_world.size());
  for (const auto& p : s.points_world) out.points_scanner.push_back(inv * p);
  return out;
}

inline double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}
inline double angleErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation() * b.rotation().transpose()).angle() * 180 / M_PI;
}

}  // namespace ess::test
