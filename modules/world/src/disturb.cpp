#include "ess/world/disturb.hpp"

#include "ess/common/rng.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

namespace ess::world {
namespace {

using ess::Rng;

Polygon2 translated(const Polygon2& p, double dx, double dy) {
  Polygon2 out = p;
  for (auto& q : out) q += Eigen::Vector2d(dx, dy);
  return out;
}

struct Placer {
  const Scene& scene;
  const DisturbConfig& cfg;
  std::vector<Polygon2> current;  // footprints at the current (possibly moved) positions

  bool fits(std::size_t i, double dx, double dy) const {
    const Polygon2 moved = translated(scene.objects[i].footprint, dx, dy);
    const auto [lo, hi] = polygonBounds(moved);
    const double m = std::max(cfg.clearance_m, 1e-3);
    if (!scene.hall.inside(lo, m) || !scene.hall.inside(hi, m)) return false;
    const double s = 0.5 * scene.hall.pillar_size_m + cfg.clearance_m;
    for (const auto& c : scene.hall.pillars) {
      const Polygon2 sq = {{c.x() - s, c.y() - s}, {c.x() + s, c.y() - s},
                           {c.x() + s, c.y() + s}, {c.x() - s, c.y() + s}};
      if (convexOverlap(moved, sq, 1e-6)) return false;
    }
    for (std::size_t j = 0; j < current.size(); ++j) {
      if (j == i) continue;
      if (convexOverlap(moved, current[j], 1e-6 - cfg.clearance_m)) return false;
    }
    return true;
  }
};

}  // namespace

DisturbPreset parseDisturbPreset(const std::string& name) {
  if (name == "small") return DisturbPreset::Small;
  if (name == "medium") return DisturbPreset::Medium;
  if (name == "big") return DisturbPreset::Big;
  if (name == "nine") return DisturbPreset::Nine;
  throw std::invalid_argument("unknown disturbance preset '" + name +
                              "' (expected small, medium, big or nine)");
}

std::string toString(DisturbPreset p) {
  switch (p) {
    case DisturbPreset::Small: return "small";
    case DisturbPreset::Medium: return "medium";
    case DisturbPreset::Big: return "big";
    default: return "nine";
  }
}

DisturbResult disturbLayout(const Scene& scene, const Layout& layout, const DisturbConfig& cfg) {
  if (scene.objects.size() != layout.objects.size())
    throw std::invalid_argument("disturbLayout: scene and layout differ in object count");
  Rng rng(cfg.seed);
  DisturbResult res;
  res.layout = layout;
  const std::size_t n = layout.objects.size();
  res.deviations.resize(n);
  for (std::size_t i = 0; i < n; ++i) res.deviations[i].name = layout.objects[i].name;

  Placer placer{scene, cfg, {}};
  for (const auto& o : scene.objects) placer.current.push_back(o.footprint);

  auto apply = [&](std::size_t i, double dx, double dy) {
    res.layout.objects[i].xyz.x() += dx;
    res.layout.objects[i].xyz.y() += dy;
    res.deviations[i].dx_m = dx;
    res.deviations[i].dy_m = dy;
    res.deviations[i].shifted = true;
    placer.current[i] = translated(scene.objects[i].footprint, dx, dy);
    ++res.num_shifted;
  };

  if (cfg.preset == DisturbPreset::Nine) {
    // Sec. 4.1.2: 3 manipulators, 4 lifters and 2 other objects, 0.10-0.20 m in x, y or both.
    std::vector<std::size_t> manip, lifters, others;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& c = scene.objects[i].category;
      if (c == "manipulator") manip.push_back(i);
      else if (c == "lifter") lifters.push_back(i);
      else if (c != "cable_channel") others.push_back(i);
    }
    rng.shuffle(manip);
    rng.shuffle(lifters);
    rng.shuffle(others);
    auto take = [&](std::vector<std::size_t>& pool, std::size_t want) {
      std::size_t got = 0;
      for (std::size_t idx : pool) {
        if (got == want) break;
        ++res.num_selected;
        bool placed = false;
        for (int t = 0; t < cfg.max_tries_per_object && !placed; ++t) {
          const int mode = static_cast<int>(rng.index(3));  // 0: x, 1: y, 2: both
          auto mag = [&] { return (0.10 + 0.10 * rng.uniform()) * (rng.uniform() < 0.5 ? -1 : 1); };
          const double dx = mode != 1 ? mag() : 0.0;
          const double dy = mode != 0 ? mag() : 0.0;
          if (placer.fits(idx, dx, dy)) {
            apply(idx, dx, dy);
            placed = true;
          }
        }
        if (placed) ++got;
        else { res.deviations[idx].placement_failed = true; ++res.num_failed; }
      }
      return got;
    };
    const std::size_t lifters_got = take(lifters, 4);
    take(manip, 3);
    take(others, 2 + (4 - lifters_got));  // a world with fewer lifters shifts other objects instead
    return res;
  }

  double variance_m2 = 0.01, ratio = 1.0 / 3.0;
  if (cfg.preset == DisturbPreset::Medium) { variance_m2 = 0.25; ratio = 2.0 / 3.0; }
  if (cfg.preset == DisturbPreset::Big) { variance_m2 = 1.0; ratio = 1.0; }
  const double sigma = std::sqrt(variance_m2);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  rng.shuffle(order);
  const auto k = static_cast<std::size_t>(std::lround(ratio * static_cast<double>(n)));
  order.resize(std::min(k, n));
  std::sort(order.begin(), order.end());  // place in layout order: reproducible and readable
  for (std::size_t idx : order) {
    ++res.num_selected;
    bool placed = false;
    for (int t = 0; t < cfg.max_tries_per_object && !placed; ++t) {
      const double dx = sigma * rng.normal(), dy = sigma * rng.normal();
      if (placer.fits(idx, dx, dy)) {
        apply(idx, dx, dy);
        placed = true;
      }
    }
    if (!placed) {
      res.deviations[idx].placement_failed = true;
      ++res.num_failed;
    }
  }
  return res;
}

}  // namespace ess::world
