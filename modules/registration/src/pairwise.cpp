// One link: robust point-to-plane ICP of a scan's sample against another scan's voxel centroids,
// coarse to fine, from the estimated poses; its residual, information and status.
#include "internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace ess::registration {

using namespace detail;

double overlapFraction(const PreparedScan& a, const PreparedScan& b, const RegistrationConfig&) {
  const auto& A = a.impl().overlap_cells;
  const auto& B = b.impl().overlap_cells;
  if (A.empty() || B.empty()) return 0.0;
  std::size_t shared = 0;
  for (std::size_t i = 0, j = 0; i < A.size() && j < B.size();) {
    if (A[i] < B[j]) ++i;
    else if (B[j] < A[i]) ++j;
    else ++shared, ++i, ++j;
  }
  return static_cast<double>(shared) / static_cast<double>(std::min(A.size(), B.size()));
}

namespace {

std::string fmt(const char* f, double v) {
  char b[96];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// The target side of a link at one level: its points, index and normals computed on demand.
class Target {
 public:
  Target(const detail::Level& lv, int k, double max_planarity) : lv_(lv), k_(k), planarity_(max_planarity) {}
  bool pair(const Eigen::Vector3f& q, float max_d2, Eigen::Vector3f& t, Eigen::Vector3f& n) {
    const auto [idx, d2] = lv_.tree->nearest(q);
    if (d2 > max_d2) return false;  // none within (an empty tree gives +inf)
    auto it = normals_.find(idx);
    if (it == normals_.end()) it = normals_.emplace(idx, pcaNormal(*lv_.tree, lv_.points, lv_.points[idx], k_, planarity_)).first;
    if (it->second.squaredNorm() == 0) return false;
    t = lv_.points[idx];
    n = it->second;
    return true;
  }

 private:
  const detail::Level& lv_;
  int k_;
  double planarity_;
  std::unordered_map<std::uint32_t, Eigen::Vector3f> normals_;
};

constexpr double kNormalAgreement = 0.8;  // |cos| between the source's and the target's normal (37 deg)

}  // namespace

Link registerPair(const PreparedScan& from, const PreparedScan& to, std::size_t fi, std::size_t ti,
                  const RegistrationConfig& c, const Eigen::Isometry3d* initial) {
  Link L;
  L.from = fi;
  L.to = ti;
  L.overlap = overlapFraction(from, to, c);
  L.initial = initial ? *initial : Eigen::Isometry3d(from.initialPose().inverse() * to.initialPose());
  Eigen::Isometry3d T = L.initial;
  const auto& cells = from.impl().overlap_cells;
  const double cell_inv = 1.0 / c.overlap_voxel_m;
  const std::size_t levels = from.levels();
  const auto& FI = from.impl();
  const auto& TI = to.impl();

  // Source points of a level inside the target's overlap cells (on the estimated poses), with normals.
  auto sourceOf = [&](std::size_t l, std::vector<Eigen::Vector3f>& pts, std::vector<Eigen::Vector3f>& nrm) {
    pts.clear();
    nrm.clear();
    const auto& lv = TI.levels[l];
    for (std::size_t s = 0; s < lv.sample.size(); ++s) {
      if (lv.sample_normals[s].squaredNorm() == 0) continue;
      const Eigen::Vector3f& p = lv.points[lv.sample[s]];
      const auto key = voxelKey((to.initialPose() * p.cast<double>()).cast<float>(), cell_inv);
      if (!std::binary_search(cells.begin(), cells.end(), key)) continue;
      pts.push_back(p);
      nrm.push_back(lv.sample_normals[s]);
    }
  };

  std::vector<Eigen::Vector3f> src, srcn;
  std::vector<double> absr;
  double dmax = 0;
  for (std::size_t l = 0; l < levels; ++l) {
    const double voxel = FI.levels[l].voxel_m;
    dmax = c.correspondence_factor * voxel;
    if (l == 0) dmax = std::max(dmax, c.first_correspondence_m);
    sourceOf(l, src, srcn);
    Target target(FI.levels[l], FI.normal_neighbours, FI.max_planarity);
    double scale = dmax;
    // Pairing (nearest neighbours, the costly part), then up to steps_per_pairing Gauss-Newton
    // steps on the same pairs (on the coarsest level one: the pairs change most there).
    struct Pair {
      Eigen::Vector3d p, t, n;
    };
    std::vector<Pair> pairs;
    const int steps = l == 0 ? 1 : c.steps_per_pairing;
    bool converged = false;
    for (int it = 0; it < c.icp_max_iterations && !converged;) {
      pairs.clear();
      {
        const Eigen::Matrix3d R = T.rotation();
        const float d2 = static_cast<float>(dmax * dmax);
        for (std::size_t k = 0; k < src.size(); ++k) {
          const Eigen::Vector3d q = T * src[k].cast<double>();
          Eigen::Vector3f t, n;
          if (!target.pair(q.cast<float>(), d2, t, n)) continue;
          if (std::abs((R * srcn[k].cast<double>()).dot(n.cast<double>())) < kNormalAgreement) continue;
          pairs.push_back({src[k].cast<double>(), t.cast<double>(), n.cast<double>()});
        }
      }
      if (pairs.size() < static_cast<std::size_t>(c.min_correspondences)) break;
      for (int step = 0; step < steps && it < c.icp_max_iterations; ++step, ++it) {
        NormalEquations ne;
        absr.clear();
        for (const auto& pr : pairs) {
          const Eigen::Vector3d q = T * pr.p;
          const double r = pr.n.dot(q - pr.t);
          absr.push_back(std::abs(r));
          const double w = tukey(r, scale);
          if (w > 0) ne.add(q, pr.n, r, w);
        }
        ++L.iterations;
        if (ne.count < static_cast<std::size_t>(c.min_correspondences)) {
          converged = true;
          break;
        }
        const Vector6d d = ne.solve();
        T = increment(d) * T;
        scale = std::clamp(4.685 * robustSigma(absr), 0.5 * voxel, dmax);
        if (d.tail<3>().norm() + 10.0 * d.head<3>().norm() < c.icp_convergence_m) {
          converged = step == 0;  // converged on fresh pairs: the level is done; else pair again
          break;
        }
      }
    }
  }

  // The finest level's verdict at the final pose.
  NormalEquations ne;
  {
    Target target(FI.levels[levels - 1], FI.normal_neighbours, FI.max_planarity);
    const Eigen::Matrix3d R = T.rotation();
    const float d2 = static_cast<float>(dmax * dmax);
    double sum_r2 = 0;
    for (std::size_t k = 0; k < src.size(); ++k) {
      const Eigen::Vector3d q = T * src[k].cast<double>();
      Eigen::Vector3f t, n;
      if (!target.pair(q.cast<float>(), d2, t, n)) continue;
      if (std::abs((R * srcn[k].cast<double>()).dot(n.cast<double>())) < kNormalAgreement) continue;
      ++L.correspondences;
      const double r = n.cast<double>().dot(q - t.cast<double>());
      if (std::abs(r) >= c.inlier_distance_m) continue;
      sum_r2 += r * r;
      ne.add(q, n.cast<double>(), r, 1.0);
    }
    L.residual_rms_m = ne.count ? std::sqrt(sum_r2 / static_cast<double>(ne.count)) : 0.0;
    L.inlier_fraction = L.correspondences ? static_cast<double>(ne.count) / static_cast<double>(L.correspondences) : 0.0;
  }
  L.relative = T;
  L.correction_m = (T.translation() - L.initial.translation()).norm();
  L.correction_rad = angleOf(Eigen::Isometry3d(T.rotation() * L.initial.rotation().transpose()));
  const double sigma = std::max(L.residual_rms_m, 1e-4);
  L.information = ne.H / (sigma * sigma);
  if (ne.count >= 6) {
    // The information about the inliers' centroid (rotations there decouple from translations).
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < src.size(); ++k) centre += T * src[k].cast<double>();
    centre /= static_cast<double>(std::max<std::size_t>(1, src.size()));
    double r2 = 0;
    for (std::size_t k = 0; k < src.size(); ++k) r2 += (T * src[k].cast<double>() - centre).squaredNorm();
    const double radius = std::sqrt(r2 / static_cast<double>(std::max<std::size_t>(1, src.size())));
    Matrix6d M = Matrix6d::Identity();  // origin increment = M * centroid increment
    M.bottomLeftCorner<3, 3>() << 0, -centre.z(), centre.y(), centre.z(), 0, -centre.x(), -centre.y(), centre.x(), 0;
    L.min_eigenvalue = normalisedMinEigenvalue(M.transpose() * ne.H * M, ne.weight, radius);
  }

  // Status.
  auto failed = [&](const std::string& why) {
    L.status = LinkStatus::Failed;
    L.reason = why;
  };
  if (L.correspondences < static_cast<std::size_t>(c.min_correspondences))
    failed(std::to_string(L.correspondences) + " paired points (< " + std::to_string(c.min_correspondences) + ")");
  else if (L.residual_rms_m > c.max_residual_rms_m)
    failed("residual " + fmt("%.1f mm", L.residual_rms_m * 1000) + " > " + fmt("%.1f mm", c.max_residual_rms_m * 1000));
  else if (L.inlier_fraction < c.min_inlier_fraction)
    failed("inliers " + fmt("%.0f %%", L.inlier_fraction * 100) + " < " + fmt("%.0f %%", c.min_inlier_fraction * 100));
  else if (L.correction_m > c.max_correction_m || L.correction_rad > c.max_correction_rad)
    failed("correction " + fmt("%.3f m", L.correction_m) + " / " + fmt("%.2f deg", L.correction_rad * 180 / M_PI) +
           " beyond the limits");
  else if (L.min_eigenvalue < c.degenerate_min_eigenvalue) {
    L.status = LinkStatus::Degenerate;
    L.reason = "geometry does not constrain every direction (smallest eigenvalue " + fmt("%.4f", L.min_eigenvalue) +
               " < " + fmt("%.4f", c.degenerate_min_eigenvalue) + ")";
  } else if (L.overlap < c.weak_overlap) {
    L.status = LinkStatus::Weak;
    L.reason = "overlap " + fmt("%.0f %%", L.overlap * 100) + " < " + fmt("%.0f %%", c.weak_overlap * 100);
  } else if (L.residual_rms_m > c.weak_residual_rms_m) {
    L.status = LinkStatus::Weak;
    L.reason = "residual " + fmt("%.1f mm", L.residual_rms_m * 1000) + " > " + fmt("%.1f mm", c.weak_residual_rms_m * 1000);
  } else if (L.inlier_fraction < c.weak_inlier_fraction) {
    L.status = LinkStatus::Weak;
    L.reason = "inliers " + fmt("%.0f %%", L.inlier_fraction * 100) + " < " + fmt("%.0f %%", c.weak_inlier_fraction * 100);
  } else {
    L.status = LinkStatus::Ok;
  }
  return L;
}

}  // namespace ess::registration
