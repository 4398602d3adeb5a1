#include "ess/check/classify.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ess::check {

double Confusion::accuracy() const { return total() == 0 ? 1.0 : static_cast<double>(tn + tp) / total(); }
double Confusion::sensitivity() const { return tp + fn == 0 ? 1.0 : static_cast<double>(tp) / (tp + fn); }
double Confusion::specificity() const { return tn + fp == 0 ? 1.0 : static_cast<double>(tn) / (tn + fp); }

Classification classify(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth,
                        double threshold_m, double border_m) {
  Classification c;
  c.threshold_m = threshold_m;
  c.border_m = border_m;
  for (const auto& r : results) {
    const auto it = truth.find(r.name);
    if (it == truth.end()) {
      ++c.no_truth;
      continue;
    }
    if (r.status != ObjectStatus::Ok) {
      ++(r.status == ObjectStatus::Missing ? c.missing : c.not_enough_data);
      continue;
    }
    const bool predicted = isShifted(r.dx_m, r.dy_m, threshold_m);
    const bool actual = isShifted(it->second.dx_m, it->second.dy_m, border_m);
    if (actual)
      (predicted ? c.matrix.tp : c.matrix.fn)++;
    else
      (predicted ? c.matrix.fp : c.matrix.tn)++;
  }
  return c;
}

std::vector<double> xyErrors(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth) {
  std::vector<double> e;
  for (const auto& r : results) {
    const auto it = truth.find(r.name);
    if (it == truth.end() || r.status != ObjectStatus::Ok) continue;
    e.push_back(std::hypot(r.dx_m - it->second.dx_m, r.dy_m - it->second.dy_m));
  }
  return e;
}

EventCounts classifyMissing(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth) {
  EventCounts e;
  for (const auto& r : results) {
    const auto it = truth.find(r.name);
    if (it == truth.end()) continue;
    const bool p = r.status == ObjectStatus::Missing, a = it->second.removed;
    (a ? (p ? e.tp : e.fn) : (p ? e.fp : e.tn))++;
  }
  return e;
}

EventCounts classifyConfiguration(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth) {
  EventCounts e;
  for (const auto& r : results) {
    const auto it = truth.find(r.name);
    if (it == truth.end() || !r.articulated) continue;
    const bool p = r.status == ObjectStatus::Ok && r.configuration_differs, a = it->second.reposed;
    (a ? (p ? e.tp : e.fn) : (p ? e.fp : e.tn))++;
  }
  return e;
}

std::vector<AddedMatch> matchUnexpected(const std::vector<UnexpectedCluster>& clusters, const std::vector<TruthAdded>& added,
                                        double max_distance_m) {
  std::vector<AddedMatch> out;
  for (const auto& a : added) {
    AddedMatch m;
    m.name = a.name;
    double best = max_distance_m;
    for (const auto& c : clusters) {
      const double d = std::hypot(c.centre.x() - a.x_m, c.centre.y() - a.y_m);
      if (d > best) continue;
      best = d;
      m.cluster = c.id;
      m.centre_error_m = d;
      const double t0 = std::max(a.size_x_m, a.size_y_m), t1 = std::min(a.size_x_m, a.size_y_m);
      const double c0 = std::max(c.size_x_m, c.size_y_m), c1 = std::min(c.size_x_m, c.size_y_m);
      m.size_error_m = std::max(std::abs(t0 - c0), std::abs(t1 - c1));
      m.height_error_m = std::abs(c.z_max_m - a.height_m);
    }
    out.push_back(m);
  }
  return out;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace ess::check
