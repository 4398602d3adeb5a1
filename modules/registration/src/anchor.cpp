// The block anchored to the hall frame: robust point-to-plane ICP of the block's points against
// the prior's shell samples (floor, walls, roof, pillars), one rigid correction for every scan.
#include "internal.hpp"

#include <algorithm>
#include <cmath>

namespace ess::registration::detail {

namespace {

// The rigid motion q -> R(omega) (q - centre) + centre + v.
Eigen::Isometry3d aboutCentre(const Vector6d& d, const Eigen::Vector3d& centre) {
  Eigen::Isometry3d X = increment(d);
  X.translation() = centre + d.tail<3>() - X.linear() * centre;
  return X;
}

}  // namespace

AnchorResult anchorBlock(const std::vector<const PreparedScan*>& scans, const std::vector<Eigen::Isometry3d>& poses,
                         const HallShell& shell, const RegistrationConfig& c) {
  AnchorResult a;
  const auto& S = shell.impl();
  // The block's points and normals in the hall frame (each scan's sample at anchor_level, thinned
  // to anchor_max_points in all).
  const auto level = static_cast<std::size_t>(c.anchor_level);
  std::size_t total = 0;
  for (const auto* s : scans) total += s->sample(level).size();
  const std::size_t stride = std::max<std::size_t>(1, (total + c.anchor_max_points - 1) / c.anchor_max_points);
  std::vector<Eigen::Vector3d> pts, nrm;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const auto& sm = scans[k]->sample(level);
    const auto& sn = scans[k]->sampleNormals(level);
    const auto& P = scans[k]->points(level);
    for (std::size_t i = 0; i < sm.size(); i += stride) {
      if (sn[i].squaredNorm() == 0) continue;
      pts.push_back(poses[k] * P[sm[i]].cast<double>());
      nrm.push_back(poses[k].linear() * sn[i].cast<double>());
    }
  }
  a.points = pts.size();
  if (S.points.empty() || pts.empty()) {
    a.reason = S.points.empty() ? "the prior has no hall shell" : "the block has no points";
    return a;
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centre += p;
  centre /= static_cast<double>(pts.size());
  double r2 = 0;
  for (const auto& p : pts) r2 += (p - centre).squaredNorm();
  const double radius = std::sqrt(r2 / static_cast<double>(pts.size()));
  const double cos_min = std::cos(c.anchor_normal_deg * M_PI / 180);

  Eigen::Isometry3d A = Eigen::Isometry3d::Identity();
  std::vector<double> absr;
  // One pass: the normal equations at A for pairing distance d and scale.
  auto pass = [&](double d, double scale, double inlier, NormalEquations& ne, std::size_t* inliers, double* sum_r2) {
    const float d2 = static_cast<float>(d * d);
    const Eigen::Matrix3d R = A.linear();
    absr.clear();
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const Eigen::Vector3d q = A * pts[k];
      const auto [idx, dd] = S.tree->nearest(q.cast<float>());
      if (dd > d2) continue;  // none within d (an empty tree gives +inf)
      const Eigen::Vector3d n = S.normals[idx].cast<double>();
      if (std::abs((R * nrm[k]).dot(n)) < cos_min) continue;
      const double r = n.dot(q - S.points[idx].cast<double>());
      absr.push_back(std::abs(r));
      if (inliers) {
        if (std::abs(r) < inlier) {
          ++*inliers;
          *sum_r2 += r * r;
          ne.add(q - centre, n, r, 1.0);
        }
        continue;
      }
      const double w = tukey(r, scale);
      if (w > 0) ne.add(q - centre, n, r, w);
    }
  };
  for (double d : c.anchor_correspondence_m) {
    double scale = d;
    for (int it = 0; it < c.icp_max_iterations; ++it) {
      NormalEquations ne;
      pass(d, scale, 0, ne, nullptr, nullptr);
      if (ne.count < 6) break;
      const Vector6d dx = ne.solve(1e-6);
      A = aboutCentre(dx, centre) * A;
      scale = std::clamp(4.685 * robustSigma(absr), 0.5 * d, d);
      if (dx.tail<3>().norm() + 10.0 * dx.head<3>().norm() < c.icp_convergence_m) break;
    }
  }
  NormalEquations ne;
  double sum_r2 = 0;
  const double last = c.anchor_correspondence_m.back();
  pass(last, last, std::min(last, c.inlier_distance_m), ne, &a.inliers, &sum_r2);
  a.residual_rms_m = a.inliers ? std::sqrt(sum_r2 / static_cast<double>(a.inliers)) : 0.0;
  a.min_eigenvalue = normalisedMinEigenvalue(ne.H, ne.weight, radius);
  a.degenerate = a.min_eigenvalue < c.degenerate_min_eigenvalue;
  a.correction = A;
  a.correction_m = (A * centre - centre).norm();  // at the block's centre
  a.correction_rad = angleOf(A);
  if (a.inliers < static_cast<std::size_t>(c.anchor_min_inliers)) {
    a.reason = std::to_string(a.inliers) + " points on the hall shell (< " + std::to_string(c.anchor_min_inliers) + ")";
    return a;
  }
  a.ok = true;
  return a;
}

ShellFit fitScanOnShell(const PreparedScan& scan, const Eigen::Isometry3d& pose, const HallShell& shell,
                        const RegistrationConfig& c) {
  ShellFit f;
  f.pose = pose;
  const auto& S = shell.impl();
  const auto level = static_cast<std::size_t>(c.anchor_level);
  const auto& sm = scan.sample(level);
  const auto& sn = scan.sampleNormals(level);
  const auto& P = scan.points(level);
  const double cos_min = std::cos(c.anchor_normal_deg * M_PI / 180);
  // The last two pairing distances of the anchoring: the block is already near.
  const auto& D = c.anchor_correspondence_m;
  std::vector<double> stages(D.end() - std::min<std::ptrdiff_t>(2, static_cast<std::ptrdiff_t>(D.size())), D.end());
  std::vector<double> absr;
  Eigen::Isometry3d T = pose;
  auto pass = [&](double d, double scale, NormalEquations& ne, bool final_pass, double& sum_r2) {
    const float d2 = static_cast<float>(d * d);
    absr.clear();
    for (std::size_t i = 0; i < sm.size(); ++i) {
      if (sn[i].squaredNorm() == 0) continue;
      const Eigen::Vector3d q = T * P[sm[i]].cast<double>();
      const auto [idx, dd] = S.tree->nearest(q.cast<float>());
      if (dd > d2) continue;  // none within d (an empty tree gives +inf)
      const Eigen::Vector3d n = S.normals[idx].cast<double>();
      if (std::abs((T.linear() * sn[i].cast<double>()).dot(n)) < cos_min) continue;
      const double r = n.dot(q - S.points[idx].cast<double>());
      absr.push_back(std::abs(r));
      if (final_pass) {
        if (std::abs(r) < std::min(d, c.inlier_distance_m)) {
          ne.add(q, n, r, 1.0);
          sum_r2 += r * r;
        }
        continue;
      }
      const double w = tukey(r, scale);
      if (w > 0) ne.add(q, n, r, w);
    }
  };
  double unused = 0;
  for (double d : stages) {
    double scale = d;
    for (int it = 0; it < c.icp_max_iterations; ++it) {
      NormalEquations ne;
      pass(d, scale, ne, false, unused);
      if (ne.count < 6) break;
      const Vector6d dx = ne.solve(1e-6);
      T = increment(dx) * T;
      scale = std::clamp(4.685 * robustSigma(absr), 0.5 * d, d);
      if (dx.tail<3>().norm() + 10.0 * dx.head<3>().norm() < c.icp_convergence_m) break;
    }
  }
  NormalEquations ne;
  double sum_r2 = 0;
  pass(stages.back(), stages.back(), ne, true, sum_r2);
  f.inliers = ne.count;
  if (ne.count < static_cast<std::size_t>(c.anchor_min_inliers)) return f;  // no factor
  f.residual_rms_m = std::sqrt(sum_r2 / static_cast<double>(ne.count));
  const double sigma = std::max(f.residual_rms_m, 1e-4);
  f.pose = T;
  f.info = ne.H / (sigma * sigma);
  return f;
}

}  // namespace ess::registration::detail
