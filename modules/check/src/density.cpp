// Density of the measured cloud (Fig. 3.10, 4.17): reference point -> nearest measured point.
#include "ess/check/check.hpp"
#include "ess/common/kdtree.hpp"
#include "ess/common/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>

namespace ess::check {
namespace {

DistanceStats statsOf(std::vector<float>& d, double cap) {
  DistanceStats s;
  s.points = d.size();
  if (d.empty()) return s;
  double sum = 0;
  std::size_t near = 0, unseen = 0;
  for (float x : d) {
    sum += x;
    if (x <= 0.01f) ++near;
    if (x >= cap) ++unseen;
  }
  s.mean_m = sum / static_cast<double>(d.size());
  s.within_1cm = static_cast<double>(near) / static_cast<double>(d.size());
  s.unseen = static_cast<double>(unseen) / static_cast<double>(d.size());
  auto at = [&](double q) {
    const auto k = static_cast<std::size_t>(q * static_cast<double>(d.size() - 1));
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
    return static_cast<double>(d[k]);
  };
  s.median_m = at(0.5);
  s.p90_m = at(0.9);
  return s;
}

}  // namespace

DensityResult computeDensity(const world::Scene& prior, const MeasuredCloud& measured, const CheckConfig& cfg,
                             const ProgressFn& progress) {
  cfg.checkValid();
  DensityResult r;
  r.map_cell_m = cfg.density_map_cell_m;
  r.histogram_bin_m = cfg.density_histogram_bin_m;
  const double cap = cfg.density_max_m;
  const auto nbins = static_cast<std::size_t>(std::ceil(cap / cfg.density_histogram_bin_m)) + 1;
  r.histogram.assign(nbins, 0);
  const auto& H = prior.hall;
  r.map_origin = Eigen::Vector2d(H.x_min_m, H.y_min_m);
  r.map_width = std::max(1, static_cast<int>(std::ceil((H.x_max_m - H.x_min_m) / r.map_cell_m)));
  r.map_height = std::max(1, static_cast<int>(std::ceil((H.y_max_m - H.y_min_m) / r.map_cell_m)));
  std::vector<double> map_sum(static_cast<std::size_t>(r.map_width) * r.map_height, 0.0);
  std::vector<std::size_t> map_n(map_sum.size(), 0);
  r.per_object.resize(prior.objects.size());
  double total_sum = 0;
  std::size_t total_n = 0, total_near = 0, total_unseen = 0;
  std::mutex m;
  std::size_t done = 0;
  const float fcap = static_cast<float>(cap);
  ess::parallelFor(prior.objects.size(), cfg.num_threads, [&](std::size_t oi) {
    const auto& o = prior.objects[oi];
    const SurfaceSamples ref =
        sampleWithNormals(o.mesh, cfg.density_reference_density_per_m2, cfg.seed * 7919 + static_cast<std::uint64_t>(oi));
    const Eigen::Vector3f lo = (o.bounds.min - Eigen::Vector3d::Constant(cap)).cast<float>();
    const Eigen::Vector3f hi = (o.bounds.max + Eigen::Vector3d::Constant(cap)).cast<float>();
    const auto idx = measured.crop(lo, hi);
    std::vector<Eigen::Vector3f> crop;
    crop.reserve(idx.size());
    for (auto k : idx) crop.push_back(measured.points()[k]);
    const KdTree3f tree(crop);
    std::vector<float> d(ref.points.size(), fcap);
    std::vector<std::size_t> hist(nbins, 0);
    std::vector<std::pair<std::size_t, float>> cells;
    cells.reserve(ref.points.size());
    for (std::size_t i = 0; i < ref.points.size(); ++i) {
      const auto& p = ref.points[i];
      if (!tree.empty()) d[i] = std::min(fcap, std::sqrt(tree.nearestWithin(p, fcap * fcap).second));
      const std::size_t b = d[i] >= fcap ? nbins - 1 : std::min(nbins - 2, static_cast<std::size_t>(d[i] / cfg.density_histogram_bin_m));
      ++hist[b];
      const int ci = static_cast<int>(std::floor((p.x() - r.map_origin.x()) / r.map_cell_m));
      const int cj = static_cast<int>(std::floor((p.y() - r.map_origin.y()) / r.map_cell_m));
      if (ci >= 0 && cj >= 0 && ci < r.map_width && cj < r.map_height)
        cells.emplace_back(static_cast<std::size_t>(cj) * r.map_width + ci, d[i]);
    }
    double sum = 0;
    std::size_t near = 0, unseen = 0;
    for (float x : d) {
      sum += x;
      near += x <= 0.01f;
      unseen += x >= fcap;
    }
    DistanceStats st = statsOf(d, cap);
    std::lock_guard<std::mutex> l(m);
    r.per_object[oi] = st;
    for (std::size_t b = 0; b < nbins; ++b) r.histogram[b] += hist[b];
    for (const auto& [c, x] : cells) {
      map_sum[c] += x;
      ++map_n[c];
    }
    total_sum += sum;
    total_n += d.size();
    total_near += near;
    total_unseen += unseen;
    if (progress) progress(++done, prior.objects.size());
  });
  r.map_mean_m.assign(map_sum.size(), -1.f);
  for (std::size_t c = 0; c < map_sum.size(); ++c)
    if (map_n[c]) r.map_mean_m[c] = static_cast<float>(map_sum[c] / static_cast<double>(map_n[c]));
  auto& s = r.overall;
  s.points = total_n;
  if (total_n) {
    s.mean_m = total_sum / static_cast<double>(total_n);
    s.within_1cm = static_cast<double>(total_near) / static_cast<double>(total_n);
    s.unseen = static_cast<double>(total_unseen) / static_cast<double>(total_n);
    // Quantiles from the histogram, interpolated inside the bin.
    auto q = [&](double f) {
      const double target = f * static_cast<double>(total_n);
      double acc = 0;
      for (std::size_t b = 0; b < nbins; ++b) {
        const double next = acc + static_cast<double>(r.histogram[b]);
        if (next >= target && r.histogram[b] > 0) {
          if (b == nbins - 1) return cap;
          return (static_cast<double>(b) + (target - acc) / static_cast<double>(r.histogram[b])) * cfg.density_histogram_bin_m;
        }
        acc = next;
      }
      return cap;
    };
    s.median_m = q(0.5);
    s.p90_m = q(0.9);
  }
  return r;
}

}  // namespace ess::check
