#pragma once
// Private to ess::registration: PCA normals (the nearest-neighbour index is ess::KdTree3f), the
// Impl structs behind the public classes, a parallel loop.

#include "ess/registration/registration.hpp"

#include "ess/common/kdtree.hpp"
#include "ess/common/parallel.hpp"

#include <atomic>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <unordered_map>

namespace ess::registration::detail {

/// The PCA normal of the k nearest points of `q` in `pts` (zero when not planar enough).
Eigen::Vector3f pcaNormal(const KdTree3f& tree, const std::vector<Eigen::Vector3f>& pts, const Eigen::Vector3f& q,
                          int k, double max_planarity);

/// Packs a voxel index (21 bits per axis).
inline std::uint64_t voxelKey(const Eigen::Vector3f& p, double inv) {
  const auto f = [inv](float v) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v * inv)) + (1 << 20)) & 0x1fffff;
  };
  return (f(p.x()) << 42) | (f(p.y()) << 21) | f(p.z());
}

struct Level {
  double voxel_m = 0;
  std::vector<Eigen::Vector3f> points;
  std::vector<std::uint32_t> sample;
  std::vector<Eigen::Vector3f> sample_normals;
  std::unique_ptr<KdTree3f> tree;
};

}  // namespace ess::registration::detail

namespace ess::registration {

struct PreparedScan::Impl {
  std::string name;
  Eigen::Isometry3d initial_pose{Eigen::Isometry3d::Identity()};
  std::vector<detail::Level> levels;
  std::vector<std::uint64_t> overlap_cells;  ///< sorted keys of the hall-frame cells it occupies (initial pose)
  std::size_t raw_points = 0;
  int normal_neighbours = 10;
  double max_planarity = 0.2;
};

struct HallShell::Impl {
  std::vector<Eigen::Vector3f> points, normals;
  std::unique_ptr<KdTree3f> tree;
};

}  // namespace ess::registration

namespace ess::registration::detail {

using ess::parallelFor;  // ess/common/parallel.hpp

/// Robust point-to-plane Gauss-Newton step accumulation and solve, shared by the pairwise ICP
/// and the anchoring. Rotations about `centre`.
struct NormalEquations {
  Matrix6d H{Matrix6d::Zero()};
  Vector6d b{Vector6d::Zero()};
  double weight = 0, wr2 = 0;
  std::size_t count = 0;
  void add(const Eigen::Vector3d& q_minus_centre, const Eigen::Vector3d& n, double r, double w) {
    Vector6d J;
    J.head<3>() = q_minus_centre.cross(n);
    J.tail<3>() = n;
    H.noalias() += w * J * J.transpose();
    b.noalias() += w * r * J;
    weight += w;
    wr2 += w * r * r;
    ++count;
  }
  void merge(const NormalEquations& o) {
    H += o.H;
    b += o.b;
    weight += o.weight;
    wr2 += o.wr2;
    count += o.count;
  }
  /// The damped solution (Levenberg: lambda * mean diagonal), zero when singular.
  Vector6d solve(double lambda = 1e-6) const;
};

/// Smallest eigenvalue of H / weight with the rotation part scaled by `radius_m` (so that every
/// direction is "metres of constraint per point").
double normalisedMinEigenvalue(const Matrix6d& H, double weight, double radius_m);

/// Tukey's biweight for residual r at scale c.
inline double tukey(double r, double c) {
  if (std::abs(r) >= c) return 0.0;
  const double u = r / c;
  const double t = 1 - u * u;
  return t * t;
}

/// Robust scale from residuals (1.4826 MAD), 0 when empty.
double robustSigma(std::vector<double>& abs_residuals);

/// Rotation-and-translation size of a transform near identity.
inline double translationOf(const Eigen::Isometry3d& T) { return T.translation().norm(); }
inline double angleOf(const Eigen::Isometry3d& T) { return Eigen::AngleAxisd(T.rotation()).angle(); }

/// Largest connected component over `edges` among `n` nodes (ties: the one with the lowest node).
std::vector<int> components(std::size_t n, const std::vector<std::pair<std::size_t, std::size_t>>& edges);

/// A pose-graph edge: measurement Z (pose of j in i's frame) with information in left increments.
struct GraphEdge {
  std::size_t i = 0, j = 0;
  Eigen::Isometry3d Z{Eigen::Isometry3d::Identity()};
  Matrix6d info{Matrix6d::Identity()};
};
/// A unary factor: node k's pose measured as Z (hall frame), information in left increments about
/// the hall origin.
struct GraphPrior {
  std::size_t k = 0;
  Eigen::Isometry3d Z{Eigen::Isometry3d::Identity()};
  Matrix6d info{Matrix6d::Identity()};
};
inline constexpr std::size_t kNoFixedNode = static_cast<std::size_t>(-1);
/// Levenberg-Marquardt on SE(3): poses (hall frame, updated in place), node `fixed` held (or none);
/// returns the iterations. Residual of an edge: incrementOf(T_i^-1 T_j Z^-1); of a prior:
/// incrementOf(T_k Z^-1).
int optimiseGraph(std::vector<Eigen::Isometry3d>& poses, const std::vector<GraphEdge>& edges, std::size_t fixed,
                  int max_iterations, const std::vector<GraphPrior>& priors = {});

}  // namespace ess::registration::detail

namespace ess::registration::detail {
/// Anchors the block (scans at `poses`, hall frame) rigidly on the shell: the correction to apply
/// on the left of every pose.
AnchorResult anchorBlock(const std::vector<const PreparedScan*>& scans, const std::vector<Eigen::Isometry3d>& poses,
                         const HallShell& shell, const RegistrationConfig& c);

/// One scan fitted on the shell alone from `pose` (the anchored block's): its pose there and the
/// information of that fit (left increments about the hall origin; near zero along what the shell
/// it sees does not constrain).
struct ShellFit {
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  Matrix6d info{Matrix6d::Zero()};
  std::size_t inliers = 0;
  double residual_rms_m = 0;
};
ShellFit fitScanOnShell(const PreparedScan& scan, const Eigen::Isometry3d& pose, const HallShell& shell,
                        const RegistrationConfig& c);
}  // namespace ess::registration::detail
