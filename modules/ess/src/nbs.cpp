#include "ess/nbs/nbs.hpp"

#include "ess/raycast/ray_caster.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>

namespace ess::nbs {
namespace {

using raycast::VoxelState;

// Per column of the band: 0 unknown, 1 known free, 2 occupied.
std::vector<std::uint8_t> columnStates(const raycast::StateGrid& g, double z0, double z1) {
  const auto& geo = g.geometry();
  const std::size_t layer = static_cast<std::size_t>(geo.size.x()) * geo.size.y();
  std::vector<std::uint8_t> col(layer, 0);
  for (int k = 0; k < geo.size.z(); ++k) {
    const double zc = geo.origin.z() + (k + 0.5) * geo.resolution;
    if (zc < z0 - 1e-9 || zc > z1 + 1e-9) continue;
    const std::uint8_t* d = g.data().data() + static_cast<std::size_t>(k) * layer;
    for (std::size_t c = 0; c < layer; ++c) {
      if (d[c] == static_cast<std::uint8_t>(VoxelState::Occupied)) col[c] = 2;
      else if (d[c] == static_cast<std::uint8_t>(VoxelState::Free) && col[c] == 0) col[c] = 1;
    }
  }
  return col;
}

pk::Grid2D emptyLike(const world::GridGeometry& geo) {
  pk::Grid2D out;
  out.origin = geo.origin.head<2>();
  out.resolution = geo.resolution;
  out.width = geo.size.x();
  out.height = geo.size.y();
  out.cells.assign(static_cast<std::size_t>(out.width) * out.height, 0);
  return out;
}

// The traversable cell nearest to `c` within `radius` cells (c itself when free), or (-1, -1).
Eigen::Vector2i nearestFree(const pk::Grid2D& g, const Eigen::Vector2i& c, int radius) {
  Eigen::Vector2i best(-1, -1);
  int bd = std::numeric_limits<int>::max();
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      const int i = c.x() + dx, j = c.y() + dy;
      if (!g.contains(i, j) || g.at(i, j)) continue;
      const int d = dx * dx + dy * dy;
      if (d < bd) { bd = d; best = {i, j}; }
    }
  return best;
}

}  // namespace

void declare(params::Schema& s, NbsConfig& c) {
  s.section("nbs", "Next-Best-Scan (Sec. 3.4.4-3.4.6)");
  s.number("neighbourhood_m", c.neighbourhood_m, "m", params::positive(), "half-size of the square neighbourhood sampled around the current SP");
  s.integer("target_samples", c.target_samples, "count", 1, 1000000, "samples per neighbourhood (the step scales with its size)");
  s.integer("min_candidates", c.min_candidates, "count", 1, 1000000, "fewer valid candidates enlarge the neighbourhood");
  s.number("enlarge_factor", c.enlarge_factor, "factor", {1, 1e9, true, false}, "neighbourhood growth per enlargement");
  s.integer("max_enlargements", c.max_enlargements, "count", 0, 100, "enlargements at most");
  s.count("low_gain", c.low_gain, "voxels",
          "0 = off (the thesis): a best gain under this also samples the ring of the next enlarged neighbourhood, while "
          "enlargements remain, so that a robot in a well-scanned corner looks farther (beyond the thesis; Sec. 4.2.3 "
          "sweep without PK: ESS beats the frontier baseline at 26 of 29 NBS scans with it, 6 of 29 without)");
  s.number("disturbance_sigma_m", c.disturbance_sigma_m, "m", params::nonNegative(),
           "sigma of the N(0, sigma^2) disturbance of each sample (the thesis: N(0, 1))");
  s.integer("retries", c.retries, "count", 1, 1000, "disturbances tried per sample");
  s.number("min_distance_m", c.min_distance_m, "m", params::nonNegative(), "minimum distance of a candidate from the current SP");
  s.number("gain_res_deg", c.gain_res_deg, "deg", {0, 45, true, false}, "gain ray resolution (eq. 3.6)");
  s.number("screen_res_deg", c.screen_res_deg, "deg", params::between(0, 45),
           "0 = off: screening, every candidate gets a gain at this coarser resolution first and only the screen_keep "
           "best get the gain at gain_res_deg; the best of those wins");
  s.integer("screen_keep", c.screen_keep, "count", 1, 1000000, "candidates kept by the screening");
  s.number("gain_z_min_m", c.gain_z_min_m, "m", params::any(), "unknown voxels count for the gain only in this height band (lower end)");
  s.number("gain_z_max_m", c.gain_z_max_m, "m", params::any(), "upper end of the gain band");
  s.count("min_gain", c.min_gain, "voxels", "below this best gain the robot returns to the start (Sec. 3.4.6)");
  s.check([&c] {
    if (!(c.gain_z_max_m > c.gain_z_min_m)) throw std::invalid_argument("gain_z_max_m must exceed gain_z_min_m");
    if (!(c.band_z_max_m > c.band_z_min_m)) throw std::invalid_argument("the footprint band is empty");
    if (!(c.robot_radius_m >= 0)) throw std::invalid_argument("the robot radius must be >= 0");
  });
}

void NbsConfig::checkValid() const {
  NbsConfig copy = *this;
  params::Schema s;
  declare(s, copy);
  s.validate();
}

pk::Grid2D traversableGrid(const raycast::StateGrid& dynamic, const NbsConfig& cfg) {
  const auto col = columnStates(dynamic, cfg.band_z_min_m, cfg.band_z_max_m);
  pk::Grid2D g = emptyLike(dynamic.geometry());
  for (std::size_t c = 0; c < col.size(); ++c) g.cells[c] = col[c] != 1;  // unknown or occupied: blocked
  return pk::inflate(g, cfg.robot_radius_m);
}

std::size_t gain(const raycast::StateGrid& model, const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& dirs,
                 double min_range_m, double max_range_m, double z_min_m, double z_max_m) {
  const raycast::DenseRayCaster caster(model);
  raycast::CastQuery q;
  q.max_range_m = max_range_m;
  q.stop_at_unknown = true;
  std::vector<raycast::RayHit> hits;
  caster.castMany(origin, dirs, q, hits);
  const auto& geo = model.geometry();
  std::vector<std::size_t> seen;
  seen.reserve(hits.size());
  for (const auto& h : hits) {
    if (h.kind != raycast::HitKind::Unknown || h.range_m < min_range_m) continue;
    const double z = geo.origin.z() + (h.voxel.z() + 0.5) * geo.resolution;
    if (z < z_min_m || z > z_max_m) continue;
    seen.push_back(geo.index(h.voxel));
  }
  std::sort(seen.begin(), seen.end());
  return static_cast<std::size_t>(std::unique(seen.begin(), seen.end()) - seen.begin());
}

NbsDecision decideNextScan(const raycast::StateGrid& static_model, const pk::Grid2D& trav, const Eigen::Vector2d& cur,
                           const raycast::ScannerModel& scanner, const NbsConfig& cfg, Rng& rng,
                           const Eigen::Vector4d* region) {
  cfg.checkValid();
  NbsDecision d;
  Eigen::Vector2i start = pk::cellOf(trav, cur);
  start = nearestFree(trav, start, static_cast<int>(std::ceil(1.0 / trav.resolution)));
  if (start.x() < 0) return d;
  const pk::ShortestPaths sp = pk::dijkstra(trav, start);
  raycast::ScannerModel m = scanner;
  m.h_res_deg = m.v_res_deg = cfg.gain_res_deg;
  const auto dirs = raycast::directionSet(m);
  // Candidates in the square of half-size `size` around `cur`, leaving out the square of half-size
  // `inner` already sampled (an enlargement samples only the new ring).
  auto sample = [&](double size, double inner, std::vector<NbsCandidate>& out) {
    const double step = 2.0 * size / std::max(1.0, std::sqrt(static_cast<double>(cfg.target_samples)));
    for (double y = cur.y() - size + 0.5 * step; y < cur.y() + size; y += step)
      for (double x = cur.x() - size + 0.5 * step; x < cur.x() + size; x += step) {
        if (std::abs(x - cur.x()) < inner && std::abs(y - cur.y()) < inner) continue;
        for (int t = 0; t < cfg.retries; ++t) {
          const Eigen::Vector2d p(x + cfg.disturbance_sigma_m * rng.normal(), y + cfg.disturbance_sigma_m * rng.normal());
          if ((p - cur).norm() < cfg.min_distance_m) continue;
          if (region && (p.x() < (*region)[0] || p.y() < (*region)[1] || p.x() > (*region)[2] || p.y() > (*region)[3]))
            continue;
          const Eigen::Vector2i c = pk::cellOf(trav, p);
          if (!trav.contains(c.x(), c.y()) || trav.at(c.x(), c.y())) continue;
          const double dist = sp.dist[static_cast<std::size_t>(c.y()) * trav.width + c.x()];
          if (!std::isfinite(dist)) continue;
          NbsCandidate nc;
          nc.xy = p;
          nc.path_m = dist * trav.resolution;
          out.push_back(nc);
          break;
        }
      }
  };
  double size = cfg.neighbourhood_m;
  std::vector<NbsCandidate> cands;
  int e = 0;
  // Too few candidates: a larger neighbourhood, sampled anew (Sec. 3.4.4).
  for (;; ++e) {
    cands.clear();
    sample(size, 0.0, cands);
    if (static_cast<int>(cands.size()) >= cfg.min_candidates || e == cfg.max_enlargements) break;
    size *= cfg.enlarge_factor;
  }
  const bool screen = cfg.screen_res_deg > cfg.gain_res_deg && cfg.screen_keep > 0;
  std::vector<Eigen::Vector3f> coarse;
  if (screen) {
    raycast::ScannerModel mc = scanner;
    mc.h_res_deg = mc.v_res_deg = cfg.screen_res_deg;
    coarse = raycast::directionSet(mc);
  }
  auto gainAt = [&](const NbsCandidate& c, const std::vector<Eigen::Vector3f>& ds) {
    return gain(static_model, {c.xy.x(), c.xy.y(), scanner.sensor_height_m}, ds, scanner.min_range_m,
                scanner.max_range_m, cfg.gain_z_min_m, cfg.gain_z_max_m);
  };
  // Gains of cs[from..]: exact (eq. 3.6) for all, or, when screening, coarse for all and exact for
  // the screen_keep best by the coarse gain (the others keep gain 0 and evaluated false).
  auto evaluate = [&](std::vector<NbsCandidate>& cs, std::size_t from) {
    std::vector<std::size_t> exact;
    if (screen) {
      for (std::size_t k = from; k < cs.size(); ++k) cs[k].screen_gain = gainAt(cs[k], coarse);
      for (std::size_t k = from; k < cs.size(); ++k) exact.push_back(k);
      const std::size_t keep = std::min(exact.size(), static_cast<std::size_t>(cfg.screen_keep));
      std::stable_sort(exact.begin(), exact.end(),
                       [&](std::size_t a, std::size_t b) { return cs[a].screen_gain > cs[b].screen_gain; });
      exact.resize(keep);
    } else {
      for (std::size_t k = from; k < cs.size(); ++k) exact.push_back(k);
    }
    for (std::size_t k : exact) {
      cs[k].gain = gainAt(cs[k], dirs);
      cs[k].evaluated = true;
    }
    for (std::size_t k : exact) {
      const auto& c = cs[k];
      if (!d.found || c.gain > d.best.gain || (c.gain == d.best.gain && c.path_m < d.best.path_m)) {
        d.best = c;
        d.found = true;
      }
    }
  };
  evaluate(cands, 0);
  // A poor best gain: the ring around the neighbourhood too, until the gain is worth it or the
  // enlargements are spent (beyond the thesis: low_gain = 0 keeps its behaviour).
  while (cfg.low_gain > 0 && (!d.found || d.best.gain < cfg.low_gain) && e < cfg.max_enlargements) {
    const double inner = size;
    size *= cfg.enlarge_factor;
    ++e;
    const std::size_t from = cands.size();
    sample(size, inner, cands);
    evaluate(cands, from);
  }
  d.enlargements = e;
  d.neighbourhood_m = size;
  d.candidates = cands;
  if (d.found && d.best.gain < cfg.min_gain) d.found = false;
  return d;
}

bool frontierGoal(const raycast::StateGrid& dynamic, const pk::Grid2D& trav, const Eigen::Vector2d& cur,
                  const NbsConfig& cfg, Eigen::Vector2d& goal, double& path_m) {
  const auto col = columnStates(dynamic, cfg.band_z_min_m, cfg.band_z_max_m);
  pk::Grid2D unknown = emptyLike(dynamic.geometry());
  for (std::size_t c = 0; c < col.size(); ++c) unknown.cells[c] = col[c] == 0;
  const pk::Grid2D near_unknown = pk::inflate(unknown, cfg.robot_radius_m + 2 * trav.resolution);
  Eigen::Vector2i start = nearestFree(trav, pk::cellOf(trav, cur), static_cast<int>(std::ceil(1.0 / trav.resolution)));
  if (start.x() < 0) return false;
  const pk::ShortestPaths sp = pk::dijkstra(trav, start);
  const int W = trav.width, H = trav.height;
  std::vector<std::uint8_t> frontier(trav.cells.size(), 0);
  for (std::size_t c = 0; c < trav.cells.size(); ++c)
    frontier[c] = !trav.cells[c] && near_unknown.cells[c] && !unknown.cells[c] && std::isfinite(sp.dist[c]);
  std::vector<int> label(trav.cells.size(), -1);
  double best_score = -1;
  for (std::size_t s = 0; s < frontier.size(); ++s) {
    if (!frontier[s] || label[s] >= 0) continue;
    std::vector<std::size_t> cluster;
    std::deque<std::size_t> q{s};
    label[s] = 1;
    while (!q.empty()) {
      const std::size_t c = q.front();
      q.pop_front();
      cluster.push_back(c);
      const int i = static_cast<int>(c % W), j = static_cast<int>(c / W);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int ni = i + dx, nj = j + dy;
          if (ni < 0 || nj < 0 || ni >= W || nj >= H) continue;
          const std::size_t n = static_cast<std::size_t>(nj) * W + ni;
          if (frontier[n] && label[n] < 0) { label[n] = 1; q.push_back(n); }
        }
    }
    if (cluster.size() < 3) continue;  // single cells are noise
    double cost = std::numeric_limits<double>::infinity();
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (auto c : cluster) {
      cost = std::min(cost, sp.dist[c] * trav.resolution);
      centroid += Eigen::Vector2d(static_cast<double>(c % W), static_cast<double>(c / W));
    }
    centroid /= static_cast<double>(cluster.size());
    const double score = static_cast<double>(cluster.size()) / (cost + 1.0);
    if (score <= best_score) continue;
    std::size_t pick = cluster.front();
    double pd = std::numeric_limits<double>::infinity();
    for (auto c : cluster) {
      const double dd = (Eigen::Vector2d(static_cast<double>(c % W), static_cast<double>(c / W)) - centroid).squaredNorm();
      if (dd < pd) { pd = dd; pick = c; }
    }
    best_score = score;
    goal = pk::cellCenter(trav, {static_cast<int>(pick % W), static_cast<int>(pick / W)});
    path_m = sp.dist[pick] * trav.resolution;
  }
  return best_score >= 0;
}

}  // namespace ess::nbs
