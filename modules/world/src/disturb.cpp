#include "ess/world/disturb.hpp"

#include "ess/common/rng.hpp"
#include "ess/world/primitives.hpp"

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
      if (j == i || current[j].empty()) continue;  // empty: removed
      if (convexOverlap(moved, current[j], 1e-6 - cfg.clearance_m)) return false;
    }
    return true;
  }
};


// A shift of 0.10-0.20 m in x, y or both (the 'nine' draw).
Eigen::Vector2d nineShift(Rng& rng) {
  const int mode = static_cast<int>(rng.index(3));  // 0: x, 1: y, 2: both
  auto mag = [&] { return (0.10 + 0.10 * rng.uniform()) * (rng.uniform() < 0.5 ? -1 : 1); };
  const double dx = mode != 1 ? mag() : 0.0;
  const double dy = mode != 0 ? mag() : 0.0;
  return {dx, dy};
}

double signedUniform(Rng& rng, double lo, double hi) { return rng.uniform(lo, hi) * (rng.uniform() < 0.5 ? -1 : 1); }

// The 'real' preset (issue #17, thesis Sec. 5.2): what an integrator's hall does to its twin.
template <class Apply>
void disturbReal(const Scene& scene, const DisturbConfig& cfg, Rng& rng, Placer& placer, DisturbResult& res,
                 const Apply& apply) {
  const std::size_t n = scene.objects.size();
  std::vector<std::size_t> manip, lifters, others, removable;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& o = scene.objects[i];
    const auto& c = o.category;
    if (c == "manipulator") {
      if (isPoseableManipulator(o.template_name)) manip.push_back(i);
    } else if (c == "lifter") {
      lifters.push_back(i);
    } else if (c != "cable_channel") {
      others.push_back(i);
      const auto sz = o.bounds.size();
      if ((c == "closet" || c == "cabinet" || c == "pallet" || c == "container" || c == "trolley" || c == "rack" ||
           c == "utility" || c == "table") && sz.z() >= 0.5)
        removable.push_back(i);
    }
  }
  rng.shuffle(manip);
  rng.shuffle(lifters);
  rng.shuffle(others);
  rng.shuffle(removable);
  std::vector<char> used(n, 0);
  // Re-posed manipulators: a joint configuration whose footprint stays clear of the others.
  std::size_t reposed = 0, shifted_reposed = 0;
  for (std::size_t i : manip) {
    if (reposed == 4) break;
    const auto& o = scene.objects[i];
    for (int t = 0; t < cfg.max_tries_per_object; ++t) {
      JointPose q;
      q.a1_rad = signedUniform(rng, 0.4, 1.2);
      q.a2_rad = signedUniform(rng, 0.12, 0.3);
      q.a3_rad = signedUniform(rng, 0.2, 0.45);
      q.a5_rad = signedUniform(rng, 0.2, 0.6);
      const std::string tname = o.template_name + "_posed_" + std::to_string(reposed + 1);
      TemplateModel m = reposedManipulator(o.template_name, q, tname);
      const Polygon2 fp = footprintOf(m.mesh.transformed(o.pose));
      Eigen::Vector2d d(0, 0);
      if (shifted_reposed < 2) d = nineShift(rng);
      const Polygon2 saved = placer.current[i];
      // fits() moves the object's own scene footprint; test the re-posed one instead.
      bool ok = true;
      {
        const Polygon2 moved = translated(fp, d.x(), d.y());
        const auto [lo, hi] = polygonBounds(moved);
        if (!scene.hall.inside(lo, 1e-3) || !scene.hall.inside(hi, 1e-3)) ok = false;
        const double s = 0.5 * scene.hall.pillar_size_m;
        for (const auto& c : scene.hall.pillars) {
          const Polygon2 sq = {{c.x() - s, c.y() - s}, {c.x() + s, c.y() - s}, {c.x() + s, c.y() + s}, {c.x() - s, c.y() + s}};
          if (ok && convexOverlap(moved, sq, 1e-6)) ok = false;
        }
        for (std::size_t j = 0; j < n && ok; ++j)
          if (j != i && !placer.current[j].empty() && convexOverlap(moved, placer.current[j], 1e-6)) ok = false;
        if (ok) placer.current[i] = moved;
      }
      if (!ok) {
        placer.current[i] = saved;
        continue;
      }
      auto& dev = res.deviations[i];
      dev.reposed = true;
      dev.joints = q;
      dev.template_name = tname;
      res.layout.objects[i].filename = tname;
      res.new_templates.push_back(std::move(m));
      ++res.num_reposed;
      used[i] = 1;
      ++reposed;
      if (d.norm() > 0) {
        const Polygon2 keep = placer.current[i];
        apply(i, d.x(), d.y());
        placer.current[i] = keep;  // the re-posed footprint, moved
        ++res.num_selected;
        ++shifted_reposed;
      }
      break;
    }
  }
  // Shifts as in 'nine': one more manipulator, 3 lifters, 2 other objects.
  auto take = [&](const std::vector<std::size_t>& pool, std::size_t want) {
    std::size_t got = 0;
    for (std::size_t idx : pool) {
      if (got == want) break;
      if (used[idx]) continue;
      ++res.num_selected;
      bool placed = false;
      for (int t = 0; t < cfg.max_tries_per_object && !placed; ++t) {
        const Eigen::Vector2d d = nineShift(rng);
        if (placer.fits(idx, d.x(), d.y())) {
          apply(idx, d.x(), d.y());
          placed = true;
        }
      }
      used[idx] = 1;
      if (placed) ++got;
      else { res.deviations[idx].placement_failed = true; ++res.num_failed; }
    }
    return got;
  };
  take(manip, 1);
  const std::size_t lifters_got = take(lifters, 3);
  take(others, 2 + (3 - lifters_got));
  // Removed: 3 objects (cabinets, closets, pallets, containers, ...) that stand on their own.
  std::vector<std::size_t> gone;
  for (std::size_t i : removable) {
    if (gone.size() == 3) break;
    if (used[i]) continue;
    used[i] = 1;
    res.deviations[i].removed = true;
    placer.current[i].clear();
    gone.push_back(i);
    ++res.num_removed;
  }
  // Added: unknown objects parked against a wall (at most 0.6 m deep, so that no scanning position
  // planned on the prior, which keeps the robot's footprint away from the walls, lies inside one),
  // at least 0.8 m from every object and pillar (outside every object's check crop).
  struct Kind {
    const char* name;
    double along, depth, height;
    bool round;
  };
  const Kind kinds[] = {{"crate", 0.5, 0.5, 0.5, false},
                        {"pallet_load", 1.2, 0.6, 1.0, false},
                        {"box", 0.35, 0.35, 0.35, false},
                        {"drum", 0.6, 0.6, 0.9, true}};
  const auto& H = scene.hall;
  int k = 0;
  for (const Kind& kind : kinds) {
    ++k;
    for (int t = 0; t < 20 * cfg.max_tries_per_object; ++t) {
      const int wall = static_cast<int>(rng.index(4));  // 0: x_min, 1: x_max, 2: y_min, 3: y_max
      const double gap = rng.uniform(0.05, 0.15) + 0.5 * kind.depth;
      const bool along_y = wall < 2;
      const double lo = (along_y ? H.y_min_m : H.x_min_m) + 1.0, hi = (along_y ? H.y_max_m : H.x_max_m) - 1.0;
      const double u = rng.uniform(lo, hi);
      double x = 0, y = 0;
      if (wall == 0) { x = H.x_min_m + gap; y = u; }
      if (wall == 1) { x = H.x_max_m - gap; y = u; }
      if (wall == 2) { y = H.y_min_m + gap; x = u; }
      if (wall == 3) { y = H.y_max_m - gap; x = u; }
      const double yaw = along_y ? 0.5 * M_PI : 0.0;  // the template's x (along) follows the wall
      const double hx = 0.5 * (along_y ? kind.depth : kind.along) + 0.8, hy = 0.5 * (along_y ? kind.along : kind.depth) + 0.8;
      const Polygon2 keepout = {{x - hx, y - hy}, {x + hx, y - hy}, {x + hx, y + hy}, {x - hx, y + hy}};
      bool ok = (Eigen::Vector2d(x, y) - H.start_xy).norm() > 2.0;
      for (std::size_t j = 0; j < placer.current.size() && ok; ++j)
        if (!placer.current[j].empty() && convexOverlap(keepout, placer.current[j], 1e-6)) ok = false;
      const double s = 0.5 * H.pillar_size_m;
      for (const auto& c : H.pillars) {
        const Polygon2 sq = {{c.x() - s, c.y() - s}, {c.x() + s, c.y() - s}, {c.x() + s, c.y() + s}, {c.x() - s, c.y() + s}};
        if (ok && convexOverlap(keepout, sq, 1e-6)) ok = false;
      }
      if (!ok) continue;
      AddedObject a;
      a.name = std::string("unknown_") + kind.name + "_" + std::to_string(k);
      a.template_name = std::string("unknown_") + kind.name;
      a.x_m = x;
      a.y_m = y;
      a.yaw_rad = yaw;
      a.size_x_m = kind.along;
      a.size_y_m = kind.depth;
      a.height_m = kind.height;
      Mesh m = kind.round ? prim::cylinderZ(0.5 * kind.along, 0.0, kind.height, 0, 0, 24)
                          : prim::box(Eigen::Vector3d(kind.along, kind.depth, kind.height), Eigen::Vector3d(0, 0, 0.5 * kind.height));
      normalizeTemplate(m);
      res.new_templates.push_back(TemplateModel{a.template_name, "unknown", m, {}});
      LayoutObject row;
      row.name = a.name;
      row.xyz = Eigen::Vector3d(x, y, 0);
      row.rpy = Eigen::Vector3d(0, 0, yaw);
      row.filename = a.template_name;
      res.layout.objects.push_back(row);
      placer.current.push_back(transformFootprint(footprintOf(m), x, y, yaw));
      res.added.push_back(a);
      break;
    }
  }
  // Removed rows last (the added rows' indices do not matter; the prior's order is kept).
  Layout kept;
  for (std::size_t i = 0; i < res.layout.objects.size(); ++i)
    if (i >= n || !res.deviations[i].removed) kept.objects.push_back(res.layout.objects[i]);
  res.layout = std::move(kept);
}

}  // namespace

DisturbPreset parseDisturbPreset(const std::string& name) {
  if (name == "small") return DisturbPreset::Small;
  if (name == "medium") return DisturbPreset::Medium;
  if (name == "big") return DisturbPreset::Big;
  if (name == "nine") return DisturbPreset::Nine;
  if (name == "real") return DisturbPreset::Real;
  throw std::invalid_argument("unknown disturbance preset '" + name +
                              "' (expected small, medium, big, nine or real)");
}

std::string toString(DisturbPreset p) {
  switch (p) {
    case DisturbPreset::Small: return "small";
    case DisturbPreset::Medium: return "medium";
    case DisturbPreset::Big: return "big";
    case DisturbPreset::Real: return "real";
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

  if (cfg.preset == DisturbPreset::Real) {
    disturbReal(scene, cfg, rng, placer, res, apply);
    return res;
  }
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
