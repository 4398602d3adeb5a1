#include "ess/localization/localizer.hpp"

#include <algorithm>
#include <cmath>

namespace ess::localization {
namespace {

double yawOf(const Eigen::Isometry3d& p) {
  const Eigen::Matrix3d R = p.linear();
  return std::atan2(R(1, 0), R(0, 0));
}
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
constexpr double kDeg = 180.0 / M_PI;

}  // namespace

TrajectoryErrors compareTrajectories(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& truth,
                                     double max_dt_s, double rpe_delta_m) {
  TrajectoryErrors e;
  if (estimate.empty() || truth.empty()) return e;
  std::vector<StampedPose> tr = truth;
  std::stable_sort(tr.begin(), tr.end(), [](const StampedPose& a, const StampedPose& b) { return a.t_s < b.t_s; });
  std::vector<double> path(tr.size(), 0.0);  // travelled distance along the truth
  for (std::size_t i = 1; i < tr.size(); ++i)
    path[i] = path[i - 1] + (tr[i].pose.translation() - tr[i - 1].pose.translation()).head<2>().norm();

  struct Match {
    const Eigen::Isometry3d* est;
    const Eigen::Isometry3d* tru;
    double s;
  };
  std::vector<Match> m;
  for (const auto& p : estimate) {
    auto it = std::lower_bound(tr.begin(), tr.end(), p.t_s, [](const StampedPose& a, double t) { return a.t_s < t; });
    std::size_t best = tr.size();
    double best_dt = max_dt_s;
    for (auto c : {it, it == tr.begin() ? it : it - 1}) {
      if (c == tr.end()) continue;
      const double dt = std::abs(c->t_s - p.t_s);
      if (dt <= best_dt) {
        best_dt = dt;
        best = static_cast<std::size_t>(c - tr.begin());
      }
    }
    if (best == tr.size()) continue;
    m.push_back({&p.pose, &tr[best].pose, path[best]});
  }
  e.matched = static_cast<int>(m.size());
  if (m.empty()) return e;
  double sxy = 0, sz = 0, syaw = 0;
  for (const auto& k : m) {
    const Eigen::Vector3d d = k.est->translation() - k.tru->translation();
    const double exy = d.head<2>().norm();
    const double eyaw = std::abs(wrap(yawOf(*k.est) - yawOf(*k.tru))) * kDeg;
    sxy += exy * exy;
    sz += d.z() * d.z();
    syaw += eyaw * eyaw;
    e.ate_xy_max_m = std::max(e.ate_xy_max_m, exy);
    e.ate_yaw_max_deg = std::max(e.ate_yaw_max_deg, eyaw);
    e.along_path_m.push_back(k.s);
    e.error_xy_m.push_back(exy);
    e.error_yaw_deg.push_back(eyaw);
  }
  const double n = static_cast<double>(m.size());
  e.ate_xy_rmse_m = std::sqrt(sxy / n);
  e.ate_z_rmse_m = std::sqrt(sz / n);
  e.ate_yaw_rmse_deg = std::sqrt(syaw / n);
  // RPE over rpe_delta_m of travelled path: the error of the relative motion.
  double rxy = 0, ryaw = 0;
  int nr = 0;
  std::size_t j = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < m.size() && m[j].s < m[i].s + rpe_delta_m) ++j;
    if (j >= m.size()) break;
    const Eigen::Isometry3d de = m[i].est->inverse() * *m[j].est;
    const Eigen::Isometry3d dt = m[i].tru->inverse() * *m[j].tru;
    const Eigen::Isometry3d err = dt.inverse() * de;
    rxy += err.translation().head<2>().squaredNorm();
    const double ey = wrap(yawOf(err)) * kDeg;
    ryaw += ey * ey;
    ++nr;
  }
  if (nr > 0) {
    e.rpe_xy_rmse_m = std::sqrt(rxy / nr);
    e.rpe_yaw_rmse_deg = std::sqrt(ryaw / nr);
  }
  return e;
}

}  // namespace ess::localization
