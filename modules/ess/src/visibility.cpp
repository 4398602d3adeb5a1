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

ExactVisibility::ExactVisibility(const raycast::StateGrid& grid, const OccupiedIndex& index)
    : grid_(grid), index_(index), free_faces_(index.size(), 0) {
  const auto& g = grid.geometry();
  const auto occ = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
  const auto& data = grid.data();
  for (std::size_t id = 0; id < index.size(); ++id) {
    const Eigen::Vector3i& v = index.voxel(id);
    std::uint8_t bits = 0;
    for (int a = 0; a < 3; ++a)
      for (int side = 0; side < 2; ++side) {
        Eigen::Vector3i u = v;
        u[a] += side ? 1 : -1;
        // A neighbour outside the grid cannot be entered from: the traversal never comes back.
        if (u[a] >= 0 && u[a] < g.size[a] && data[g.index(u)] != occ) bits |= static_cast<std::uint8_t>(1u << (2 * a + side));
      }
    free_faces_[id] = bits;
  }
}

BitSet ExactVisibility::visibleFrom(const Eigen::Vector3d& o, double min_range_m, double max_range_m,
                                    ExactVisibilityStats* stats) const {
  const auto& g = grid_.geometry();
  const double r = g.resolution, a = 0.499 * r;
  // An origin outside (or on the border of) the grid box: the traversal clips the ray to the box,
  // which the face argument below does not cover; the reference answers.
  const Eigen::Vector3d box_lo = g.origin, box_hi = g.origin + g.size.cast<double>() * r;
  if (!((o.array() > box_lo.array() + r).all() && (o.array() < box_hi.array() - r).all())) {
    const raycast::DenseRayCaster dense(grid_);
    BitSet ref = visibility3DReverse(dense, index_, o, min_range_m, max_range_m);
    if (stats) {
      *stats = ExactVisibilityStats{};
      stats->visible = ref.count();
    }
    return ref;
  }
  const Eigen::Vector3i ov = g.voxelOf(o);
  const raycast::DenseRayFan fan(grid_, o);
  ExactVisibilityStats st;
  BitSet seen(index_.size());
  const auto& data = grid_.data();
  const auto occ = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
  const Eigen::Vector3d inv_r = Eigen::Vector3d::Constant(1.0 / r);
  const Eigen::Vector3i size = g.size;

  // Is the point o + t d (t < 1: before the sample point p = o + d) at least 1 % of a voxel
  // inside an occupied voxel other than v? Then the traversal towards p, which follows the ray
  // to within micrometres, is in that voxel there and cannot have entered v before (the ray
  // enters the convex v once, and p lies in it): the ray is blocked.
  const Eigen::Vector3d o_vox = (o - g.origin).cwiseProduct(inv_r);  // the origin in voxel units
  // Is the point o + t d (t < 1: before the sample point p = o + d; d_vox = d in voxel units) at
  // least 1 % of a voxel inside an occupied voxel other than v? Then the traversal towards p,
  // which follows the ray to within micrometres, is in that voxel there and cannot have entered v
  // before (the ray enters the convex v once, and p lies in it): the ray is blocked.
  const auto blockedAt = [&](const Eigen::Vector3d& d_vox, double t, const Eigen::Vector3i& v) {
    if (!(t > 0.0 && t < 1.0)) return false;
    int idx[3];
    for (int ax = 0; ax < 3; ++ax) {
      const double f = o_vox[ax] + t * d_vox[ax];
      const double fl = std::floor(f);
      const double fr = f - fl;
      if (fr < 0.01 || fr > 0.99) return false;
      idx[ax] = static_cast<int>(fl);
      if (idx[ax] < 0 || idx[ax] >= size[ax]) return false;
    }
    if (idx[0] == v.x() && idx[1] == v.y() && idx[2] == v.z()) return false;
    return data[(static_cast<std::size_t>(idx[2]) * size.y() + idx[1]) * size.x() + idx[0]] == occ;
  };
  // Probes around the distance `hint_m` from the origin where another ray met an occupied voxel.
  const auto probe = [&](const Eigen::Vector3d& d, double len, double hint_m, const Eigen::Vector3i& v) {
    if (!(hint_m > 0.0)) return false;
    const Eigen::Vector3d d_vox = d.cwiseProduct(inv_r);
    const double inv_len = 1.0 / len;
    for (const double k : {0.0, -0.4, 0.4, -0.8, 0.8})
      if (blockedAt(d_vox, (hint_m + k * r) * inv_len, v)) return true;
    return false;
  };

  double prev_hint = -1.0;  // where the previous voxel's rays were blocked, m
  for (std::size_t id = 0; id < index_.size(); ++id) {
    const Eigen::Vector3i& v = index_.voxel(id);
    const Eigen::Vector3d c = g.center(v);
    const double dist = (c - o).norm();  // as visibility3DReverse
    if (dist < min_range_m || dist > max_range_m) continue;
    ++st.in_range;
    const bool at_origin = v == ov;
    if (!at_origin) {
      // A ray moving +x (some sample point has x above the origin's) enters by the -x face, etc.
      std::uint8_t need = 0;
      for (int ax = 0; ax < 3; ++ax) {
        const double dc = c[ax] - o[ax];
        if (dc > -0.5 * r) need |= static_cast<std::uint8_t>(1u << (2 * ax));
        if (dc < 0.5 * r) need |= static_cast<std::uint8_t>(1u << (2 * ax + 1));
      }
      if ((free_faces_[id] & need) == 0) {
        ++st.hidden_faces;
        continue;
      }
    }
    bool visible = false;
    double hint = prev_hint;
    const std::size_t casts0 = st.casts;
    // The set is the same whichever sample ray shows the voxel, so the likeliest go first. A ray
    // to a sample point enters the voxel by the face it crosses last; a point just inside the
    // face towards the origin on one axis and at the far side on the others is entered by that
    // face, so for each free face towards the origin (the axis the view runs most along first)
    // that corner goes first (a far floor voxel's centre ray passes through the floor before it,
    // its far upper corner does not), then the centre, then the other corners. The voxel holding
    // the origin keeps the reference's order and plain casts (there a sample point may coincide
    // with the origin, where the reference stops).
    int order[9];
    int n_order = 0;
    if (at_origin) {
      for (int k = 0; k < 9; ++k) order[n_order++] = k;
    } else {
      int near = 0;
      for (int ax = 0; ax < 3; ++ax)
        if (o[ax] > c[ax]) near |= 1 << ax;
      const int far = near ^ 7;
      int axes[3] = {0, 1, 2};
      const Eigen::Vector3d ad = (c - o).cwiseAbs();
      if (ad[axes[0]] < ad[axes[1]]) std::swap(axes[0], axes[1]);
      if (ad[axes[1]] < ad[axes[2]]) std::swap(axes[1], axes[2]);
      if (ad[axes[0]] < ad[axes[1]]) std::swap(axes[0], axes[1]);
      bool used[9] = {false};
      const auto add = [&](int smp) {
        if (!used[smp]) {
          used[smp] = true;
          order[n_order++] = smp;
        }
      };
      for (int ax : axes) {
        if (ad[ax] < 0.5 * r) continue;
        const int face_bit = 2 * ax + (o[ax] > c[ax] ? 1 : 0);
        if (free_faces_[id] & (1u << face_bit)) add(1 + (far ^ (1 << ax)));
      }
      add(0);
      for (int k = 1; k < 9; ++k) add(k);
    }
    for (int k = 0; k < 9 && !visible; ++k) {
      const int s = order[k];
      const Eigen::Vector3d p = s == 0 ? c
                                       : Eigen::Vector3d(c + Eigen::Vector3d((s - 1) & 1 ? a : -a, (s - 1) & 2 ? a : -a,
                                                                             (s - 1) & 4 ? a : -a));
      const Eigen::Vector3d d = p - o;
      const double len = d.norm();
      if (len <= 0) break;
      if (!at_origin && probe(d, len, hint, v)) {
        ++st.proven_blocked;
        continue;
      }
      const auto hit = fan.cast(d / len, len + r);
      ++st.casts;
      if (hit.kind != raycast::HitKind::Occupied) continue;
      if (hit.voxel == v)
        visible = true;
      else
        hint = hit.range_m;
    }
    prev_hint = visible ? -1.0 : hint;
    if (visible) st.casts_visible += st.casts - casts0;
    if (visible) {
      seen.set(id);
      ++st.visible;
    }
  }
  if (stats) *stats = st;
  return seen;
}

}  // namespace ess::pk
