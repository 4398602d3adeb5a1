// The pose graph: Levenberg-Marquardt on SE(3) over left increments, numeric Jacobians (a few
// dozen scans: a dense 6n x 6n system is instant).
#include "internal.hpp"

#include <Eigen/Cholesky>

namespace ess::registration::detail {

namespace {

Vector6d residual(const Eigen::Isometry3d& Ti, const Eigen::Isometry3d& Tj, const GraphEdge& e) {
  return incrementOf(Eigen::Isometry3d(Ti.inverse() * Tj * e.Z.inverse()));
}

double cost(const std::vector<Eigen::Isometry3d>& poses, const std::vector<GraphEdge>& edges,
            const std::vector<GraphPrior>& priors) {
  double s = 0;
  for (const auto& p : priors) {
    const Vector6d r = incrementOf(Eigen::Isometry3d(poses[p.k] * p.Z.inverse()));
    s += r.dot(p.info * r);
  }
  for (const auto& e : edges) {
    const Vector6d r = residual(poses[e.i], poses[e.j], e);
    s += r.dot(e.info * r);
  }
  return s;
}

}  // namespace

int optimiseGraph(std::vector<Eigen::Isometry3d>& poses, const std::vector<GraphEdge>& edges, std::size_t fixed,
                  int max_iterations, const std::vector<GraphPrior>& priors) {
  const std::size_t n = poses.size();
  if (n == 0 || (edges.empty() && priors.empty())) return 0;
  // Variable index of each node (the fixed one has none).
  std::vector<int> var(n, -1);
  int nv = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (k != fixed) var[k] = nv++;
  const int N = 6 * nv;
  double lambda = 1e-4;
  double current = cost(poses, edges, priors);
  int it = 0;
  constexpr double h = 1e-7;
  for (; it < max_iterations; ++it) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N, N);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(N);
    for (const auto& e : edges) {
      const Vector6d r0 = residual(poses[e.i], poses[e.j], e);
      Eigen::Matrix<double, 6, 12> J = Eigen::Matrix<double, 6, 12>::Zero();
      for (int side = 0; side < 2; ++side) {
        const std::size_t node = side == 0 ? e.i : e.j;
        if (var[node] < 0) continue;
        for (int d = 0; d < 6; ++d) {
          Vector6d dx = Vector6d::Zero();
          dx(d) = h;
          const Eigen::Isometry3d Tp = increment(dx) * poses[node];
          dx(d) = -h;
          const Eigen::Isometry3d Tm = increment(dx) * poses[node];
          const Vector6d rp = side == 0 ? residual(Tp, poses[e.j], e) : residual(poses[e.i], Tp, e);
          const Vector6d rm = side == 0 ? residual(Tm, poses[e.j], e) : residual(poses[e.i], Tm, e);
          J.col(6 * side + d) = (rp - rm) / (2 * h);
        }
      }
      const Eigen::Matrix<double, 12, 12> JtJ = J.transpose() * e.info * J;
      const Eigen::Matrix<double, 12, 1> Jtr = J.transpose() * e.info * r0;
      const int vi[2] = {var[e.i], var[e.j]};
      for (int a = 0; a < 2; ++a) {
        if (vi[a] < 0) continue;
        b.segment<6>(6 * vi[a]) += Jtr.segment<6>(6 * a);
        for (int c = 0; c < 2; ++c)
          if (vi[c] >= 0) H.block<6, 6>(6 * vi[a], 6 * vi[c]) += JtJ.block<6, 6>(6 * a, 6 * c);
      }
    }
    for (const auto& p : priors) {
      if (var[p.k] < 0) continue;
      const Vector6d r0 = incrementOf(Eigen::Isometry3d(poses[p.k] * p.Z.inverse()));
      Matrix6d J;
      for (int d = 0; d < 6; ++d) {
        Vector6d dx = Vector6d::Zero();
        dx(d) = h;
        const Vector6d rp = incrementOf(Eigen::Isometry3d(increment(dx) * poses[p.k] * p.Z.inverse()));
        dx(d) = -h;
        const Vector6d rm = incrementOf(Eigen::Isometry3d(increment(dx) * poses[p.k] * p.Z.inverse()));
        J.col(d) = (rp - rm) / (2 * h);
      }
      H.block<6, 6>(6 * var[p.k], 6 * var[p.k]) += J.transpose() * p.info * J;
      b.segment<6>(6 * var[p.k]) += J.transpose() * p.info * r0;
    }
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal() += lambda * H.diagonal().cwiseMax(1e-9);
      const Eigen::VectorXd dx = A.ldlt().solve(-b);
      if (!dx.allFinite()) {
        lambda *= 10;
        continue;
      }
      std::vector<Eigen::Isometry3d> trial = poses;
      for (std::size_t k = 0; k < n; ++k)
        if (var[k] >= 0) trial[k] = increment(dx.segment<6>(6 * var[k])) * poses[k];
      const double c = cost(trial, edges, priors);
      if (c <= current) {
        const double gain = current - c;
        poses = std::move(trial);
        current = c;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (dx.cwiseAbs().maxCoeff() < 1e-9 || gain <= 1e-12 * (1 + current)) return it + 1;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return it;
}

}  // namespace ess::registration::detail
