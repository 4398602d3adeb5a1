// Model surfaces: samples with normals, nearest-neighbour index, point-to-plane ICP.
#include "ess/check/check.hpp"
#include "ess/common/kdtree.hpp"
#include "ess/sim/mesh_scene.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace ess::check {

SurfaceSamples sampleWithNormals(const world::Mesh& mesh, double density_per_m2, std::uint64_t seed) {
  SurfaceSamples s;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& fc = mesh.faces[f];
    const Eigen::Vector3d a = mesh.vertices[fc[0]], b = mesh.vertices[fc[1]], c = mesh.vertices[fc[2]];
    const Eigen::Vector3d cr = (b - a).cross(c - a);
    const double area = 0.5 * cr.norm();
    if (!(area > 0)) continue;
    const Eigen::Vector3f n = (cr / cr.norm()).cast<float>();
    const double expected = area * density_per_m2;
    std::size_t k = static_cast<std::size_t>(std::floor(expected));
    if (u(rng) < expected - std::floor(expected)) ++k;
    for (std::size_t i = 0; i < k; ++i) {
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1) {
        r1 = 1 - r1;
        r2 = 1 - r2;
      }
      s.points.push_back((a + r1 * (b - a) + r2 * (c - a)).cast<float>());
      s.normals.push_back(n);
    }
  }
  return s;
}

SurfaceSamples exteriorSamples(const world::Mesh& mesh, const SurfaceSamples& samples) {
  if (samples.points.empty() || mesh.empty()) return samples;
  const sim::MeshScene scene(mesh, std::vector<std::int32_t>(mesh.faces.size(), 0));
  // 64 directions spread over the sphere (a Fibonacci lattice); each side uses the ones in its half.
  constexpr int kDirs = 64;
  constexpr double kOffset = 0.002;  // m off the face: inside a 2 cm door, clear of float noise
  std::vector<Eigen::Vector3d> dirs;
  dirs.reserve(kDirs);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < kDirs; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / kDirs, r = std::sqrt(1.0 - z * z), a = golden * k;
    dirs.emplace_back(r * std::cos(a), r * std::sin(a), z);
  }
  const double inf = std::numeric_limits<double>::infinity();
  auto escapes = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    const Eigen::Vector3d o = p + kOffset * n;
    if (!scene.intersect(o, n, 0.0, inf).hit) return true;
    for (const auto& d : dirs)
      if (d.dot(n) > 0.05 && !scene.intersect(o, d, 0.0, inf).hit) return true;
    return false;
  };
  SurfaceSamples out;
  out.points.reserve(samples.points.size());
  out.normals.reserve(samples.normals.size());
  for (std::size_t k = 0; k < samples.points.size(); ++k) {
    const Eigen::Vector3d p = samples.points[k].cast<double>(), n = samples.normals[k].cast<double>();
    if (escapes(p, n) || escapes(p, -n)) {
      out.points.push_back(samples.points[k]);
      out.normals.push_back(samples.normals[k]);
    }
  }
  return out;
}

struct SurfaceModel::Impl {
  SurfaceSamples samples;
  KdTree3f tree;
  explicit Impl(SurfaceSamples s) : samples(std::move(s)), tree(samples.points) {}
};

SurfaceModel::SurfaceModel(SurfaceSamples samples) : impl_(std::make_unique<Impl>(std::move(samples))) {}
SurfaceModel::~SurfaceModel() = default;
SurfaceModel::SurfaceModel(SurfaceModel&&) noexcept = default;
SurfaceModel& SurfaceModel::operator=(SurfaceModel&&) noexcept = default;
const SurfaceSamples& SurfaceModel::samples() const { return impl_->samples; }
std::pair<std::uint32_t, float> SurfaceModel::nearest(const Eigen::Vector3f& p) const { return impl_->tree.nearest(p); }
std::pair<std::uint32_t, float> SurfaceModel::nearestWithin(const Eigen::Vector3f& p, float max_d2) const {
  return impl_->tree.nearestWithin(p, max_d2);
}

namespace {
Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& w) {
  const double th = w.norm();
  if (th < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}
}  // namespace

IcpResult SurfaceModel::icp(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& initial,
                            const CheckConfig& cfg) const {
  IcpResult r;
  r.measured_to_model = initial;
  const auto& S = impl_->samples;
  if (points.empty() || S.points.empty()) return r;
  const double spacing = 1.0 / std::sqrt(cfg.icp_reference_density_per_m2);
  double maxd = cfg.icp_max_correspondence_m;
  const double huber = 0.5 * cfg.inlier_distance_m;
  Eigen::Isometry3d T = initial;
  int it = 0;
  for (; it < cfg.icp_max_iterations; ++it) {
    // Linearise about the centroid of the transformed points for a well-conditioned system.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : points) c += T * p.cast<double>();
    c /= static_cast<double>(points.size());
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    std::size_t pairs = 0;
    const float maxd2 = static_cast<float>((maxd + spacing) * (maxd + spacing));
    for (const auto& p : points) {
      const Eigen::Vector3d q = T * p.cast<double>();
      const auto [idx, d2] = impl_->tree.nearestWithin(q.cast<float>(), maxd2);
      if (d2 >= maxd2) continue;
      const Eigen::Vector3d n = S.normals[idx].cast<double>();
      const double res = n.dot(q - S.points[idx].cast<double>());
      if (std::abs(res) > maxd) continue;
      Eigen::Matrix<double, 6, 1> J;
      J.head<3>() = (q - c).cross(n);
      J.tail<3>() = n;
      const double w = std::abs(res) <= huber ? 1.0 : huber / std::abs(res);
      H += w * J * J.transpose();
      g += w * J * res;
      ++pairs;
    }
    if (pairs < 6) break;
    const double lambda = cfg.icp_damping * H.trace() / 6.0 + 1e-12;
    H.diagonal().array() += lambda;
    const Eigen::Matrix<double, 6, 1> x = -H.ldlt().solve(g);
    if (!x.allFinite()) break;
    const Eigen::Matrix3d R = rotationFromVector(x.head<3>());
    Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
    D.linear() = R;
    D.translation() = c - R * c + x.tail<3>();
    T = D * T;
    // Largest displacement of a point within 1 m of the centroid.
    const double step = x.tail<3>().norm() + x.head<3>().norm();
    if (step < cfg.icp_convergence_m) {
      if (maxd <= cfg.icp_min_correspondence_m + 1e-12) break;
      maxd = std::max(cfg.icp_min_correspondence_m, 0.5 * maxd);
    } else if (it % 5 == 4) {
      maxd = std::max(cfg.icp_min_correspondence_m, 0.7 * maxd);
    }
  }
  IcpResult e = evaluate(points, T, cfg);
  e.iterations = it;
  return e;
}

IcpResult SurfaceModel::evaluate(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& T,
                                 const CheckConfig& cfg) const {
  IcpResult r;
  r.measured_to_model = T;
  const auto& S = impl_->samples;
  if (points.empty() || S.points.empty()) return r;
  const double spacing = 1.0 / std::sqrt(cfg.icp_reference_density_per_m2);
  double sse = 0;
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  const float pp2 = static_cast<float>((cfg.inlier_distance_m + spacing) * (cfg.inlier_distance_m + spacing));
  for (const auto& p : points) {
    const Eigen::Vector3d q = T * p.cast<double>();
    const auto [idx, d2] = impl_->tree.nearestWithin(q.cast<float>(), pp2);
    if (d2 >= pp2) continue;
    const Eigen::Vector3d n = S.normals[idx].cast<double>();
    const double res = n.dot(q - S.points[idx].cast<double>());
    if (std::abs(res) > cfg.inlier_distance_m) continue;
    ++r.inliers;
    sse += res * res;
    A += n.head<2>() * n.head<2>().transpose();
  }
  r.fitness = static_cast<double>(r.inliers) / static_cast<double>(points.size());
  r.rmse_m = r.inliers ? std::sqrt(sse / static_cast<double>(r.inliers)) : 0.0;
  r.xy_constraint = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(A).eigenvalues()(0);
  return r;
}

void offsetsFromMotion(const Eigen::Isometry3d& motion, const Eigen::Vector3d& o, ObjectResult& r) {
  r.motion = motion;
  const Eigen::Vector3d d = motion * o - o;
  r.dx_m = d.x();
  r.dy_m = d.y();
  r.dz_m = d.z();
  const Eigen::Matrix3d R = motion.linear();
  // R = Rz(yaw) Ry(pitch) Rx(roll)
  r.dpitch_rad = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  r.droll_rad = std::atan2(R(2, 1), R(2, 2));
  r.dyaw_rad = std::atan2(R(1, 0), R(0, 0));
}

const char* toString(ObjectStatus s) {
  return s == ObjectStatus::Ok ? "ok" : s == ObjectStatus::Missing ? "missing" : "not_enough_data";
}

}  // namespace ess::check
