#include "ess/pk/visibility.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace ess::pk {

std::size_t BitSet::count() const {
  std::size_t c = 0;
  for (auto w : words_) c += static_cast<std::size_t>(__builtin_popcountll(w));
  return c;
}

std::size_t BitSet::countNotIn(const BitSet& o) const {
  std::size_t c = 0;
  for (std::size_t i = 0; i < words_.size(); ++i) c += static_cast<std::size_t>(__builtin_popcountll(words_[i] & ~o.words_[i]));
  return c;
}

void BitSet::unite(const BitSet& o) {
  for (std::size_t i = 0; i < words_.size(); ++i) words_[i] |= o.words_[i];
}

void BitSet::intersect(const BitSet& o) {
  for (std::size_t i = 0; i < words_.size(); ++i) words_[i] &= o.words_[i];
}

bool BitSet::isSubsetOf(const BitSet& o) const { return countNotIn(o) == 0; }

std::vector<std::size_t> BitSet::members() const {
  std::vector<std::size_t> m;
  for (std::size_t w = 0; w < words_.size(); ++w) {
    std::uint64_t x = words_[w];
    while (x) {
      const int b = __builtin_ctzll(x);
      m.push_back(w * 64 + static_cast<std::size_t>(b));
      x &= x - 1;
    }
  }
  return m;
}

std::vector<Eigen::Vector2i> bresenhamLine(const Eigen::Vector2i& end) {
  std::vector<Eigen::Vector2i> out;
  int x = 0, y = 0;
  const int dx = std::abs(end.x()), dy = -std::abs(end.y());
  const int sx = end.x() > 0 ? 1 : -1, sy = end.y() > 0 ? 1 : -1;
  int err = dx + dy;
  while (x != end.x() || y != end.y()) {
    const int e2 = 2 * err;
    if (e2 >= dy) { err += dy; x += sx; }
    if (e2 <= dx) { err += dx; y += sy; }
    out.emplace_back(x, y);
  }
  return out;
}

std::vector<Eigen::Vector2i> circlePoints(CircleMethod method, int r, double res_deg) {
  std::vector<Eigen::Vector2i> pts;
  if (r <= 0) return pts;
  if (method == CircleMethod::Bresenham) {
    int x = 0, y = r, d = 1 - r;
    std::set<std::pair<int, int>> s;
    while (x <= y) {
      for (const auto& p : {std::pair{x, y}, {y, x}, {-x, y}, {-y, x}, {x, -y}, {y, -x}, {-x, -y}, {-y, -x}})
        s.insert(p);
      if (d < 0) {
        d += 2 * x + 3;
      } else {
        d += 2 * (x - y) + 5;
        --y;
      }
      ++x;
    }
    for (const auto& [a, b] : s) pts.emplace_back(a, b);
    std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) {
      return std::atan2(a.y(), a.x()) < std::atan2(b.y(), b.x());
    });
  } else {
    const int n = static_cast<int>(std::lround(360.0 / res_deg));
    for (int k = 0; k < n; ++k) {
      const double t = (-180.0 + k * res_deg) * M_PI / 180.0;
      const Eigen::Vector2i p(static_cast<int>(std::floor(r * std::cos(t))), static_cast<int>(std::floor(r * std::sin(t))));
      if (pts.empty() || pts.back() != p) pts.push_back(p);
    }
    if (pts.size() > 1 && pts.front() == pts.back()) pts.pop_back();
  }
  return pts;
}

RayTable2D buildRayTable(CircleMethod method, int radius_cells, double res_deg) {
  RayTable2D t;
  t.radius_cells = radius_cells;
  for (const auto& p : circlePoints(method, radius_cells, res_deg))
    if (p != Eigen::Vector2i::Zero()) t.rays.push_back(bresenhamLine(p));
  return t;
}

BitSet visibility2D(const world::Grid2D& g, const RayTable2D& table, const Eigen::Vector2i& c, double min_r) {
  BitSet seen(g.cells.size());
  const double min_r2 = min_r * min_r;
  for (const auto& ray : table.rays) {
    for (const auto& off : ray) {
      const int i = c.x() + off.x(), j = c.y() + off.y();
      if (!g.contains(i, j)) break;
      const bool occ = g.at(i, j) != 0;
      if (static_cast<double>(off.squaredNorm()) < min_r2) {
        if (occ) break;  // blocked before the scanner could measure anything
        continue;
      }
      seen.set(static_cast<std::size_t>(j) * g.width + i);
      if (occ) break;
    }
  }
  return seen;
}

OccupiedIndex::OccupiedIndex(const raycast::StateGrid& grid, double z_min_m, double z_max_m) {
  const auto& g = grid.geometry();
  id_of_.assign(g.numVoxels(), -1);
  const auto& d = grid.data();
  std::size_t lin = 0;
  for (int k = 0; k < g.size.z(); ++k) {
    const double zc = g.origin.z() + (k + 0.5) * g.resolution;
    const bool counted = zc >= z_min_m && zc <= z_max_m;
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i, ++lin)
        if (counted && d[lin] == static_cast<std::uint8_t>(raycast::VoxelState::Occupied)) {
          id_of_[lin] = static_cast<std::int32_t>(voxels_.size());
          voxels_.emplace_back(i, j, k);
        }
  }
}

BitSet visibility3DForward(const raycast::RayCaster& caster, const OccupiedIndex& index, const Eigen::Vector3d& o,
                           const std::vector<Eigen::Vector3f>& dirs, double min_range_m, double max_range_m) {
  BitSet seen(index.size());
  std::vector<raycast::RayHit> hits;
  raycast::CastQuery q;
  q.max_range_m = max_range_m;
  caster.castMany(o, dirs, q, hits);
  const auto& g = caster.geometry();
  for (const auto& h : hits) {
    if (h.kind != raycast::HitKind::Occupied || h.range_m < min_range_m) continue;
    const auto id = index.idOf(g.index(h.voxel));
    if (id >= 0) seen.set(static_cast<std::size_t>(id));
  }
  return seen;
}

BitSet visibility3DReverse(const raycast::RayCaster& caster, const OccupiedIndex& index, const Eigen::Vector3d& o,
                           double min_range_m, double max_range_m) {
  BitSet seen(index.size());
  const auto& g = caster.geometry();
  // Sample points close to the corners: a grazing ray (the floor far away) reaches the voxel only
  // through a thin sliver of its top face, so the points must lie just inside the surface.
  const double r = g.resolution, a = 0.499 * r;
  for (std::size_t id = 0; id < index.size(); ++id) {
    const Eigen::Vector3i& v = index.voxel(id);
    const Eigen::Vector3d c = g.center(v);
    const double dist = (c - o).norm();
    if (dist < min_range_m || dist > max_range_m) continue;
    for (int s = 0; s < 9; ++s) {
      const Eigen::Vector3d p = s == 0 ? c
                                       : Eigen::Vector3d(c + Eigen::Vector3d((s - 1) & 1 ? a : -a, (s - 1) & 2 ? a : -a,
                                                                             (s - 1) & 4 ? a : -a));
      const Eigen::Vector3d d = p - o;
      const double len = d.norm();
      if (len <= 0) break;
      raycast::CastQuery q;
      q.max_range_m = len + r;
      const auto h = caster.cast(o, d / len, q);
      if (h.kind == raycast::HitKind::Occupied && h.voxel == v) {
        seen.set(id);
        break;
      }
    }
  }
  return seen;
}

}  // namespace ess::pk
