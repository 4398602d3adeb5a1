#include "ess/pk/visibility.hpp"

#include <algorithm>
#include <array>
#include <limits>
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

OccupiedIndex::OccupiedIndex(const raycast::StateGrid& grid, double z_min_m, double z_max_m, bool lookup) {
  const auto& g = grid.geometry();
  if (lookup) id_of_.assign(g.numVoxels(), -1);
  const auto& d = grid.data();
  std::size_t lin = 0;
  for (int k = 0; k < g.size.z(); ++k) {
    const double zc = g.origin.z() + (k + 0.5) * g.resolution;
    const bool counted = zc >= z_min_m && zc <= z_max_m;
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i, ++lin)
        if (counted && d[lin] == static_cast<std::uint8_t>(raycast::VoxelState::Occupied)) {
          if (lookup) id_of_[lin] = static_cast<std::int32_t>(voxels_.size());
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

namespace {
// visibility3DReverse, with the sample that showed each visible voxel when `first_sample` is given.
BitSet reverseTest(const raycast::RayCaster& caster, const OccupiedIndex& index, const Eigen::Vector3d& o,
                   double min_range_m, double max_range_m, std::vector<std::int8_t>* first_sample) {
  BitSet seen(index.size());
  if (first_sample) first_sample->assign(index.size(), -1);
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
        if (first_sample) (*first_sample)[id] = static_cast<std::int8_t>(s);
        break;
      }
    }
  }
  return seen;
}
}  // namespace

BitSet visibility3DReverse(const raycast::RayCaster& caster, const OccupiedIndex& index, const Eigen::Vector3d& o,
                           double min_range_m, double max_range_m) {
  return reverseTest(caster, index, o, min_range_m, max_range_m, nullptr);
}

namespace {

constexpr auto kOcc = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
constexpr int kBrick = 2;  // edge (voxels) of the bricks the depth bound is written by

// ---- The dense caster's traversal, replayed with a tie guard ----------------------------------
//
// raycast::DenseRayCaster (castRay's Amanatides-Woo walk) moves from voxel to voxel at the crossing
// distances t0[a] + k td[a] of each axis a, computed by repeated additions, always across the
// smallest one (on equal t the higher axis). Whenever the smallest crossing is more than kTieT
// below the next one, the voxel it enters does not depend on the last bits of those additions, so
// a walk that starts from crossings computed as t0 + k td (a few ulps from the repeated sums, far
// below kTieT) visits exactly the caster's voxels. The walk gives up (the caller then casts with
// raycast::DenseRayFan) where two crossings come closer than kTieT.
constexpr double kTieT = 1e-9;  // m along the ray; the sums differ by < 1e-11 for rays < 1000 m

// ray_caster.cpp's per-origin constants (Grid, Ray) for an origin inside the grid.
struct DdaFrame {
  const std::uint8_t* data;
  long n[3], off[3], stride[3];
  double res;
  float of[3];  // the origin rounded to float, as the caster (OctoMap's point3d)
  long ov[3];
  double border[3][2];
  DdaFrame(const raycast::StateGrid& grid, const Eigen::Vector3d& origin) {
    const auto& ge = grid.geometry();
    data = grid.data().data();
    res = ge.resolution;
    const double inv_res = 1.0 / res;
    for (int a = 0; a < 3; ++a) {
      n[a] = ge.size[a];
      off[a] = std::lround(ge.origin[a] / res);
      of[a] = static_cast<float>(origin[a]);
      ov[a] = static_cast<long>(std::floor(of[a] * inv_res)) - off[a];
      const double c = (static_cast<double>(ov[a] + off[a]) + 0.5) * res;
      border[a][0] = c + static_cast<double>(-1 * res * 0.5);
      border[a][1] = c + static_cast<double>(1 * res * 0.5);
    }
    stride[0] = 1;
    stride[1] = n[0];
    stride[2] = n[0] * n[1];
  }
  bool originInside() const {
    for (int a = 0; a < 3; ++a)
      if (ov[a] < 0 || ov[a] >= n[a]) return false;
    return true;
  }
  long index(const long v[3]) const { return v[0] + v[1] * stride[1] + v[2] * stride[2]; }
};

// One ray's setup, as ray_caster.cpp's setup() computes it from DenseRayFan::cast's direction.
struct DdaRay {
  double d[3], t0[3], td[3];
  double inv_td[3];  // 1 / td, to count crossings (the counts are checked against the crossings)
  int step[3];
};

bool ddaSetup(const DdaFrame& f, const Eigen::Vector3d& dir, DdaRay& r) {
  const float fx = static_cast<float>(dir.x()), fy = static_cast<float>(dir.y()), fz = static_cast<float>(dir.z());
  const float norm_sq = fx * fx + fy * fy + fz * fz;
  const double norm = std::sqrt(static_cast<double>(norm_sq));
  if (!(norm > 0.0)) return false;
  const float fnorm = static_cast<float>(norm);
  r.d[0] = fx / fnorm;
  r.d[1] = fy / fnorm;
  r.d[2] = fz / fnorm;
  for (int a = 0; a < 3; ++a) {
    // castRay's tMax = (border - origin) / direction and tDelta = res / |direction|, here through
    // one reciprocal: within 2 ulps of the caster's, far below kTieT.
    if (r.d[a] != 0.0) {
      const bool up = r.d[a] > 0.0;
      const double inv = 1.0 / r.d[a];
      r.step[a] = up ? 1 : -1;
      r.t0[a] = (f.border[a][up] - f.of[a]) * inv;
      r.td[a] = f.res * std::fabs(inv);
      r.inv_td[a] = std::fabs(r.d[a]) / f.res;
    } else {
      r.step[a] = 0;
      r.t0[a] = r.td[a] = std::numeric_limits<double>::max();
      r.inv_td[a] = 0.0;
    }
  }
  return true;
}

enum : long { kWalkTie = -1, kWalkResumeTie = -2, kWalkFar = -3 };

constexpr unsigned kJumpMin = 4;  // jump where the free cube reaches at least 3 voxels around

// The caster's walk from the voxel it is in at distance `x` (every voxel before is known to be
// free): the linear index of the first occupied voxel, or kWalkResumeTie (a crossing within kTieT
// of x), kWalkTie (two crossings within kTieT, or the walk leaves the grid), kWalkFar (no occupied
// voxel entered below t_end). `steps` counts the voxel steps and jumps.
//
// `dist` holds per voxel 0 when it is occupied, else its chessboard distance D (capped at 255) to
// the nearest occupied voxel: every voxel within D - 1 steps on each axis is free, so where D is
// at least kJumpMin the walk moves to the crossings just before it leaves that cube (each axis
// advanced by the crossings below, computed as tm + m td and checked to be kTieT clear of the
// jump point: the caster, whose sums differ by a few ulps, is in the same voxel there, having
// passed only voxels of the cube).
long ddaWalk(const DdaFrame& f, const std::uint8_t* dist, const DdaRay& r, double x, double t_end, std::size_t& steps) {
  double tm[3];
  long v[3];
  for (int a = 0; a < 3; ++a) {
    v[a] = f.ov[a];
    tm[a] = r.t0[a];
    if (r.step[a] == 0 || !(x > r.t0[a])) continue;
    const long k = static_cast<long>(std::floor((x - r.t0[a]) * r.inv_td[a])) + 1;  // crossings below x
    const double prev = r.t0[a] + static_cast<double>(k - 1) * r.td[a];
    tm[a] = r.t0[a] + static_cast<double>(k) * r.td[a];
    if (!(prev < x - kTieT) || !(tm[a] > x + kTieT)) return kWalkResumeTie;
    v[a] += r.step[a] * k;
    if (v[a] < 0 || v[a] >= f.n[a]) return kWalkResumeTie;
  }
  long idx = f.index(v);
  const long ss[3] = {r.step[0] * f.stride[0], r.step[1] * f.stride[1], r.step[2] * f.stride[2]};
  std::size_t n = 0;
  unsigned here = dist[idx];  // the current voxel's distance (it is free)
  for (;;) {
    if (here >= kJumpMin) {
      // Leave the cube of free voxels around v just before its border.
      const double span = static_cast<double>(here - 1);
      const double xe = std::min(tm[0] + span * r.td[0], std::min(tm[1] + span * r.td[1], tm[2] + span * r.td[2])) - 4 * kTieT;
      if (xe < t_end) {
        long m[3];
        bool ok = true;
        for (int a = 0; a < 3 && ok; ++a) {
          m[a] = 0;
          if (r.step[a] == 0 || !(xe > tm[a])) {
            ok = r.step[a] == 0 || tm[a] > xe + kTieT;
            continue;
          }
          m[a] = static_cast<long>(std::ceil((xe - tm[a]) * r.inv_td[a]));  // crossings at or above tm below xe
          const double last = tm[a] + static_cast<double>(m[a] - 1) * r.td[a];
          const double next = tm[a] + static_cast<double>(m[a]) * r.td[a];
          ok = last < xe - kTieT && next > xe + kTieT && m[a] < static_cast<long>(here);
        }
        if (ok && (m[0] | m[1] | m[2])) {
          for (int a = 0; a < 3; ++a) {
            if (!m[a]) continue;
            tm[a] += static_cast<double>(m[a]) * r.td[a];
            v[a] += r.step[a] * m[a];
            idx += ss[a] * m[a];
          }
          ++n;
          here = dist[idx];
          continue;
        }
      }
    }
    int dim;
    double second;
    if (tm[0] < tm[1]) {
      if (tm[0] < tm[2]) {
        dim = 0;
        second = std::min(tm[1], tm[2]);
      } else {
        dim = 2;
        second = tm[0];
      }
    } else if (tm[1] < tm[2]) {
      dim = 1;
      second = std::min(tm[0], tm[2]);
    } else {
      dim = 2;
      second = tm[1];
    }
    if (!(second - tm[dim] > kTieT)) return steps += n, kWalkTie;
    if (tm[dim] > t_end) return steps += n, kWalkFar;
    tm[dim] += r.td[dim];
    v[dim] += r.step[dim];
    idx += ss[dim];
    ++n;
    if (v[dim] < 0 || v[dim] >= f.n[dim]) return steps += n, kWalkTie;
    here = dist[idx];
    if (here == 0) return steps += n, idx;
  }
}

// Chessboard distance transform of the occupied voxels (two chamfer passes over the
// 26-neighbourhood with unit weights, exact for this metric): 0 where occupied, else the
// distance in voxels to the nearest occupied voxel, capped at 255.
std::vector<std::uint8_t> chessboardDistance(const raycast::StateGrid& grid) {
  const auto& ge = grid.geometry();
  const long nx = ge.size[0], ny = ge.size[1], nz = ge.size[2];
  const auto& d = grid.data();
  std::vector<std::uint8_t> out(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) out[i] = (d[i] & kOcc) ? 0 : 255;
  const long sy = nx, sz = nx * ny;
  // Per row: the minimum over the causal rows' 3-neighbourhoods first (loops over whole rows,
  // which the compiler vectorises), then the running minimum along the row in the pass's
  // direction; each voxel gets min(itself, that minimum + 1, its predecessor + 1), as in one loop
  // over the voxels, with 255 + 1 saturating at 255 (the cap).
  std::vector<std::uint8_t> nb(static_cast<std::size_t>(nx));
  const auto up = [](std::uint8_t v) { return static_cast<std::uint8_t>(v == 255 ? 255 : v + 1); };
  for (int pass = 0; pass < 2; ++pass) {
    const long dir = pass == 0 ? 1 : -1;
    for (long zi = 0; zi < nz; ++zi) {
      const long z = pass == 0 ? zi : nz - 1 - zi;
      for (long yi = 0; yi < ny; ++yi) {
        const long y = pass == 0 ? yi : ny - 1 - yi;
        // The causal neighbours: the 9 of the previous plane, the 3 of the previous row, the
        // previous voxel of this row (in the pass's direction).
        const std::uint8_t* rows[4];
        int nr = 0;
        const long pz = z - dir, py = y - dir;
        if (pz >= 0 && pz < nz)
          for (long dy = -1; dy <= 1; ++dy)
            if (y + dy >= 0 && y + dy < ny) rows[nr++] = out.data() + pz * sz + (y + dy) * sy;
        if (py >= 0 && py < ny) rows[nr++] = out.data() + z * sz + py * sy;
        std::uint8_t* const row = out.data() + z * sz + y * sy;
        std::uint8_t* const m = nb.data();
        for (long x = 0; x < nx; ++x) m[x] = 255;
        for (int k = 0; k < nr; ++k) {
          const std::uint8_t* const q = rows[k];
          for (long x = 0; x < nx; ++x) m[x] = std::min(m[x], q[x]);
          for (long x = 1; x < nx; ++x) m[x] = std::min(m[x], q[x - 1]);
          for (long x = 0; x + 1 < nx; ++x) m[x] = std::min(m[x], q[x + 1]);
        }
        for (long x = 0; x < nx; ++x) m[x] = std::min(row[x], up(m[x]));
        std::uint8_t prev = 255;  // the predecessor's value (none before the row's first voxel)
        if (dir > 0)
          for (long x = 0; x < nx; ++x) row[x] = prev = std::min(m[x], up(prev));
        else
          for (long x = nx - 1; x >= 0; --x) row[x] = prev = std::min(m[x], up(prev));
      }
    }
  }
  return out;
}

// ---- A lower bound of the distance to the first occupied voxel, per direction -----------------
//
// A cube map around the origin (6 faces of N x N bins, N = 256, u = a / |k|, v = b / |k| for the
// main axis k) with a mip pyramid: the occupied voxels a ray from the origin can enter first (with
// a free face towards the origin), by bricks of kBrick^3 voxels (the box around a brick's such
// voxels), write the box's distance from the origin into the bins its projection (the projected
// corners, a convex polygon) can cover, at the pyramid level where that is at most 4 x 4 cells;
// after a push-down, level 0 holds per bin the least such distance. A ray whose direction lies in
// a bin enters no occupied voxel before that distance: at the distance t where it enters one, its
// point lies on that voxel's face, so its direction is in the box's projection and t is at least
// the box's distance. (Measured on the factory: bricks of 2 and N = 256 beat voxels, bricks of 3
// and N = 128, 512 or 1024, the maps' memory traffic against the casts' walks.)
/// The cube map's face axes for a direction of absolute components (ax, ay, az): the main axis k
/// (the largest, ties to the lower axis) and the face's (u, v) axes a < b, the other two.
struct CubeAxes {
  int k, a, b;
};
inline CubeAxes cubeAxes(double ax, double ay, double az) {
  if (ax >= ay && ax >= az) return {0, 1, 2};
  if (ay >= az) return {1, 0, 2};
  return {2, 0, 1};
}

class DepthMap {
 public:
  static constexpr int kLog = 8, kN = 1 << kLog, kLevels = kLog + 1;

  DepthMap() {
    std::size_t total = 0;
    for (int l = 0; l < kLevels; ++l) {
      offset_[l] = total;
      total += 6 * static_cast<std::size_t>(kN >> l) * static_cast<std::size_t>(kN >> l);
    }
    cells_.resize(total);
  }
  void reset() { std::fill(cells_.begin(), cells_.end(), std::numeric_limits<float>::infinity()); }

  // Bin of coordinate u in [-1, 1] (clamped).
  static int bin(double u) {
    const double b = std::floor((u + 1.0) * (0.5 * kN));
    return b < 0 ? 0 : b >= kN ? kN - 1 : static_cast<int>(b);
  }
  // Writes `depth` over the level-0 bins [i0, i1] x [j0, j1] of `face`.
  void write(int face, int i0, int i1, int j0, int j1, float depth) {
    int l = 0;
    while (l < kLevels - 1 && ((i1 >> l) - (i0 >> l) > 3 || (j1 >> l) - (j0 >> l) > 3)) ++l;
    const int nl = kN >> l;
    float* base = cells_.data() + offset_[l] + static_cast<std::size_t>(face) * nl * nl;
    for (int j = j0 >> l; j <= (j1 >> l); ++j)
      for (int i = i0 >> l; i <= (i1 >> l); ++i) {
        float& c = base[static_cast<std::size_t>(j) * nl + i];
        if (depth < c) c = depth;
      }
  }
  void writeFace(int face, float depth) { write(face, 0, kN - 1, 0, kN - 1, depth); }
  void finish() {
    for (int l = kLevels - 2; l >= 0; --l) {
      const int nl = kN >> l;
      for (int face = 0; face < 6; ++face) {
        float* c = cells_.data() + offset_[l] + static_cast<std::size_t>(face) * nl * nl;
        const float* p = cells_.data() + offset_[l + 1] + static_cast<std::size_t>(face) * (nl / 2) * (nl / 2);
        for (int j = 0; j < nl; ++j)
          for (int i = 0; i < nl; ++i) {
            const float q = p[static_cast<std::size_t>(j >> 1) * (nl / 2) + (i >> 1)];
            float& x = c[static_cast<std::size_t>(j) * nl + i];
            if (q < x) x = q;
          }
      }
    }
  }
  // Face of main axis k and sign s: 2k + (s > 0); its (u, v) axes are the other two, ascending.
  float query(const double d[3]) const { return cells_[offset_[0] + cell(d)]; }
  // The finest level's cell of direction d (any length): face 2k + (d_k > 0), then its bins.
  static std::size_t cell(const double d[3]) {
    const auto [k, a, b] = cubeAxes(std::fabs(d[0]), std::fabs(d[1]), std::fabs(d[2]));
    const double inv = 1.0 / std::fabs(d[k]);
    const int face = 2 * k + (d[k] > 0 ? 1 : 0);
    return static_cast<std::size_t>(face) * kN * kN + static_cast<std::size_t>(bin(d[b] * inv)) * kN + static_cast<std::size_t>(bin(d[a] * inv));
  }

 private:
  std::size_t offset_[kLevels];
  std::vector<float> cells_;
};

// ---- An upper bound of the distance by which a ray surely meets an occupied voxel --------------
//
// The same cube map (level 0 only): every box of occupied voxels (the grid's occupied voxels
// merged greedily into boxes) writes, over the bins whose directions all meet its near face (the
// face towards the origin on a cube face's axis), shrunk to 1 % of a voxel inside the box, the
// largest distance at which they meet it. A ray whose direction lies in such a bin passes 1 % of
// a voxel inside occupied voxels by that distance; the traversal, micrometres off the ray, is in
// one of them there.
class CoverMap {
 public:
  static constexpr int kN = DepthMap::kN;
  CoverMap() : cells_(6 * static_cast<std::size_t>(kN) * kN) {}
  void reset() { std::fill(cells_.begin(), cells_.end(), std::numeric_limits<float>::infinity()); }
  // The box [lo, hi] (relative to the origin, m), shrunk by mu, on every cube face it lies in front
  // of; `add` is added to each written distance.
  void write(const double lo[3], const double hi[3], double mu, double add) {
    for (int k = 0; k < 3; ++k) {
      const int a = k == 0 ? 1 : 0, b = k == 2 ? 1 : 2;
      for (int side = 0; side < 2; ++side) {
        const double z = (side ? lo[k] : -hi[k]) + mu;  // the shrunk near face's distance along the axis
        if (!(z > mu)) continue;
        const double inv = 1.0 / z;
        const double u0 = (lo[a] + mu) * inv, u1 = (hi[a] - mu) * inv;
        const double v0 = (lo[b] + mu) * inv, v1 = (hi[b] - mu) * inv;
        // Bins entirely inside [u0, u1] x [v0, v1].
        const int i0 = std::max(0, static_cast<int>(std::ceil((u0 + 1.0) * (0.5 * kN) + 1e-7)));
        const int i1 = std::min(kN, static_cast<int>(std::floor((u1 + 1.0) * (0.5 * kN) - 1e-7)));
        const int j0 = std::max(0, static_cast<int>(std::ceil((v0 + 1.0) * (0.5 * kN) + 1e-7)));
        const int j1 = std::min(kN, static_cast<int>(std::floor((v1 + 1.0) * (0.5 * kN) - 1e-7)));
        if (i0 >= i1 || j0 >= j1) continue;
        float* face = cells_.data() + static_cast<std::size_t>(2 * k + side) * kN * kN;
        const double step = 2.0 / kN, z2 = z * z;
        for (int j = j0; j < j1; ++j) {
          const double ve = std::max(std::fabs(j * step - 1.0), std::fabs((j + 1) * step - 1.0));
          const double base = 1.0 + ve * ve;
          float* row = face + static_cast<std::size_t>(j) * kN;
          for (int i = i0; i < i1; ++i) {
            const double ue = std::max(std::fabs(i * step - 1.0), std::fabs((i + 1) * step - 1.0));
            const float c = static_cast<float>(std::sqrt(z2 * (base + ue * ue)) * (1 + 1e-6) + add);
            if (c < row[i]) row[i] = c;
          }
        }
      }
    }
  }
  // The largest bound over the bins the directions to the points within `half` of `dc` (per
  // axis; relative to the origin) can lie in, when those are at most 3 x 3 bins of one face;
  // else NaN.
  float boxBound(const double dc[3], double half) const {
    const double ax = std::fabs(dc[0]), ay = std::fabs(dc[1]), az = std::fabs(dc[2]);
    const auto [k, a, b] = cubeAxes(ax, ay, az);
    const double z = std::fabs(dc[k]);
    if (!(z > 2 * half)) return std::numeric_limits<float>::quiet_NaN();
    const double i1 = 1.0 / (z - half), i2 = 1.0 / (z + half);
    const double ua = dc[a] - half, ub = dc[a] + half, va = dc[b] - half, vb = dc[b] + half;
    const double umin = std::min(ua * i1, ua * i2), umax = std::max(ub * i1, ub * i2);
    const double vmin = std::min(va * i1, va * i2), vmax = std::max(vb * i1, vb * i2);
    if (!(umin > -1 && umax < 1 && vmin > -1 && vmax < 1)) return std::numeric_limits<float>::quiet_NaN();
    const int bi0 = DepthMap::bin(umin - 1e-9), bi1 = DepthMap::bin(umax + 1e-9);
    const int bj0 = DepthMap::bin(vmin - 1e-9), bj1 = DepthMap::bin(vmax + 1e-9);
    if (bi1 - bi0 > 2 || bj1 - bj0 > 2) return std::numeric_limits<float>::quiet_NaN();
    const float* face = cells_.data() + static_cast<std::size_t>(2 * k + (dc[k] > 0 ? 1 : 0)) * kN * kN;
    float m = 0;
    for (int j = bj0; j <= bj1; ++j)
      for (int i = bi0; i <= bi1; ++i) m = std::max(m, face[static_cast<std::size_t>(j) * kN + i]);
    return m;
  }
  // The bound for the direction d (any length).
  float query(const double d[3]) const { return cells_[DepthMap::cell(d)]; }

 private:
  std::vector<float> cells_;
};

// Corners (bit 0: +x, bit 1: +y, bit 2: +z) of the faces in a face mask (bit 2a: -a, 2a+1: +a).
constexpr std::uint8_t cornersOf(unsigned faces) {
  std::uint8_t m = 0;
  for (unsigned c = 0; c < 8; ++c)
    for (unsigned a = 0; a < 3; ++a)
      if ((faces >> (2 * a + ((c >> a) & 1u))) & 1u) m = static_cast<std::uint8_t>(m | (1u << c));
  return m;
}

// Writes one box (relative to the origin: lo, hi) whose faces in `corners` can be entered first.
// `reach`: a box straddling a cube face's base plane meets that face's pyramid only within this
// distance of the origin (the pyramid holds no point farther than sqrt(3) |z| and |z| <= edge there).
void rasterize(DepthMap& dm, const double lo[3], const double hi[3], std::uint8_t corners, float depth,
               double dist, double reach) {
  constexpr double kUv = 1e-9;  // slack of the projected rectangle (rounding of the projections)
  // The common case: the whole box well inside one face's pyramid (z > 0 over it); there u = q_a / z
  // is least at q_a = lo_a (at the z end that makes lo_a / z least) and greatest at q_a = hi_a.
  {
    const double cx = lo[0] + hi[0], cy = lo[1] + hi[1], cz = lo[2] + hi[2];
    const double ax = std::fabs(cx), ay = std::fabs(cy), az = std::fabs(cz);
    const auto [k, a, b] = cubeAxes(ax, ay, az);
    const bool up = (k == 0 ? cx : k == 1 ? cy : cz) > 0;
    const double zlo = up ? lo[k] : -hi[k], zhi = up ? hi[k] : -lo[k];
    if (zlo > 0) {
      const double i1 = 1.0 / zlo, i2 = 1.0 / zhi;
      const double umin = std::min(lo[a] * i1, lo[a] * i2), umax = std::max(hi[a] * i1, hi[a] * i2);
      const double vmin = std::min(lo[b] * i1, lo[b] * i2), vmax = std::max(hi[b] * i1, hi[b] * i2);
      constexpr double kIn = 1 - 1e-7;
      if (umin > -kIn && umax < kIn && vmin > -kIn && vmax < kIn) {
        dm.write(2 * k + (up ? 1 : 0), DepthMap::bin(umin - kUv), DepthMap::bin(umax + kUv), DepthMap::bin(vmin - kUv),
                 DepthMap::bin(vmax + kUv), depth);
        return;
      }
    }
  }
  // Otherwise each face: the corners of the faces that can be entered, projected where all lie in
  // front of its base plane; a part behind it means the box straddles that plane.
  double q[8][3];
  int nc = 0;
  for (unsigned c = 0; c < 8; ++c)
    if ((corners >> c) & 1u) {
      q[nc][0] = (c & 1u) ? hi[0] : lo[0];
      q[nc][1] = (c & 2u) ? hi[1] : lo[1];
      q[nc][2] = (c & 4u) ? hi[2] : lo[2];
      ++nc;
    }
  for (int k = 0; k < 3; ++k) {
    const int a = k == 0 ? 1 : 0, b = k == 2 ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      const double s = side ? 1.0 : -1.0;
      int pos = 0;
      double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
      for (int i = 0; i < nc; ++i) {
        const double z = s * q[i][k];
        if (z > 0) {
          ++pos;
          umin = std::min(umin, q[i][a] / z);
          umax = std::max(umax, q[i][a] / z);
          vmin = std::min(vmin, q[i][b] / z);
          vmax = std::max(vmax, q[i][b] / z);
        }
      }
      if (pos == 0) continue;  // behind the face's base plane: outside its pyramid
      if (pos < nc) {
        if (dist <= reach) dm.writeFace(2 * k + side, depth);
        continue;
      }
      if (umax < -1 - kUv || umin > 1 + kUv || vmax < -1 - kUv || vmin > 1 + kUv) continue;
      dm.write(2 * k + side, DepthMap::bin(umin - kUv), DepthMap::bin(umax + kUv), DepthMap::bin(vmin - kUv),
               DepthMap::bin(vmax + kUv), depth);
    }
  }
}

}  // namespace

ExactVisibility::ExactVisibility(const raycast::StateGrid& grid, const OccupiedIndex& index)
    : grid_(grid), index_(index), free_faces_(index.size(), 0), dist_(chessboardDistance(grid)) {
  const auto& g = grid.geometry();
  const auto& data = grid.data();
  const auto freeFaces = [&](const Eigen::Vector3i& v) {
    std::uint8_t bits = 0;
    for (int a = 0; a < 3; ++a)
      for (int side = 0; side < 2; ++side) {
        Eigen::Vector3i u = v;
        u[a] += side ? 1 : -1;
        // A neighbour outside the grid cannot be entered from: the traversal never comes back.
        if (u[a] >= 0 && u[a] < g.size[a] && data[g.index(u)] != kOcc) bits |= static_cast<std::uint8_t>(1u << (2 * a + side));
      }
    return bits;
  };
  for (std::size_t id = 0; id < index.size(); ++id) free_faces_[id] = freeFaces(index.voxel(id));
  // The occupied voxels with a free face, gathered in bricks of kBrick^3 voxels: per brick the
  // box around them and the union of their free faces.
  const int bx = (g.size.x() + kBrick - 1) / kBrick, by = (g.size.y() + kBrick - 1) / kBrick;
  const int bz = (g.size.z() + kBrick - 1) / kBrick;
  std::vector<std::int32_t> slot(static_cast<std::size_t>(bx) * by * bz, -1);
  std::size_t lin = 0;
  for (int k = 0; k < g.size.z(); ++k)
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i, ++lin) {
        if (data[lin] != kOcc) continue;
        const std::uint8_t f = freeFaces({i, j, k});
        if (!f) continue;
        std::int32_t& sl = slot[(static_cast<std::size_t>(k / kBrick) * by + j / kBrick) * bx + i / kBrick];
        if (sl < 0) {
          sl = static_cast<std::int32_t>(boundary_.size());
          boundary_.push_back({{i, j, k}, {i, j, k}, 0});
        }
        Boundary& b = boundary_[static_cast<std::size_t>(sl)];
        const int v[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) {
          b.lo[a] = std::min(b.lo[a], v[a]);
          b.hi[a] = std::max(b.hi[a], v[a]);
        }
        b.free_faces |= f;
      }
  // Occupied boxes: from each occupied voxel not yet in a box, the longest free run along x, then
  // as many such rows along y, then as many such layers along z.
  std::vector<std::uint8_t> taken(data.size(), 0);
  const long nx = g.size.x(), ny = g.size.y(), nz = g.size.z();
  const auto solidAt = [&](long i, long j, long k) {
    const std::size_t l = static_cast<std::size_t>((k * ny + j) * nx + i);
    return (data[l] & kOcc) && !taken[l];
  };
  for (long k = 0; k < nz; ++k)
    for (long j = 0; j < ny; ++j)
      for (long i = 0; i < nx; ++i) {
        if (!solidAt(i, j, k)) continue;
        long i1 = i, j1 = j, k1 = k;
        while (i1 + 1 < nx && solidAt(i1 + 1, j, k)) ++i1;
        const auto rowFree = [&](long jj, long kk) {
          for (long ii = i; ii <= i1; ++ii)
            if (!solidAt(ii, jj, kk)) return false;
          return true;
        };
        while (j1 + 1 < ny && rowFree(j1 + 1, k)) ++j1;
        const auto layerFree = [&](long kk) {
          for (long jj = j; jj <= j1; ++jj)
            if (!rowFree(jj, kk)) return false;
          return true;
        };
        while (k1 + 1 < nz && layerFree(k1 + 1)) ++k1;
        for (long kk = k; kk <= k1; ++kk)
          for (long jj = j; jj <= j1; ++jj)
            for (long ii = i; ii <= i1; ++ii) taken[static_cast<std::size_t>((kk * ny + jj) * nx + ii)] = 1;
        solids_.push_back({{static_cast<std::int32_t>(i), static_cast<std::int32_t>(j), static_cast<std::int32_t>(k)},
                           {static_cast<std::int32_t>(i1), static_cast<std::int32_t>(j1), static_cast<std::int32_t>(k1)}});
      }
}

bool ExactVisibility::handles(const raycast::StateGrid& grid, const Eigen::Vector3d& o) {
  const auto& g = grid.geometry();
  const double r = g.resolution;
  const DdaFrame frame(grid, o);
  // An origin outside (or on the border of) the grid box: the traversal clips the ray to the box,
  // which the face argument of visibleFrom does not cover; an occupied origin voxel stops every
  // ray at once.
  const Eigen::Vector3d box_lo = g.origin, box_hi = g.origin + g.size.cast<double>() * r;
  return (o.array() > box_lo.array() + r).all() && (o.array() < box_hi.array() - r).all() && frame.originInside() &&
         grid.data()[static_cast<std::size_t>(frame.index(frame.ov))] != kOcc;
}

BitSet ExactVisibility::visibleFrom(const Eigen::Vector3d& o, double min_range_m, double max_range_m,
                                    ExactVisibilityStats* stats, std::vector<std::int8_t>* first_sample) const {
  const auto& g = grid_.geometry();
  const double r = g.resolution, a = 0.499 * r;
  const DdaFrame frame(grid_, o);
  // Where the fast path does not hold (handles()), the reference answers.
  if (!handles(grid_, o)) {
    const raycast::DenseRayCaster dense(grid_);
    BitSet ref = reverseTest(dense, index_, o, min_range_m, max_range_m, first_sample);
    if (stats) {
      *stats = ExactVisibilityStats{};
      stats->visible = ref.count();
    }
    return ref;
  }
  const raycast::DenseRayFan fan(grid_, o);
  ExactVisibilityStats st;
  BitSet seen(index_.size());
  if (first_sample) first_sample->assign(index_.size(), -1);
  const auto& data = grid_.data();
  const Eigen::Vector3d inv_r = Eigen::Vector3d::Constant(1.0 / r);
  const Eigen::Vector3i size = g.size;

  // The depth bound from the float origin (the caster's), with margins far above the rounding of
  // the projections and of the ray's length (the float direction's norm is 1 within 1e-6).
  thread_local DepthMap dm;
  dm.reset();
  {
    const double of[3] = {frame.of[0], frame.of[1], frame.of[2]};
    const double reach = std::sqrt(3.0) * r * 1.01 + 1e-6;
    const std::uint8_t* corner_table = nullptr;
    static const auto table = [] {
      std::array<std::uint8_t, 64> t{};
      for (unsigned f = 0; f < 64; ++f) t[f] = cornersOf(f);
      return t;
    }();
    corner_table = table.data();
    for (const Boundary& b : boundary_) {
      double lo[3], hi[3];
      std::uint8_t facing = 0;
      double d2 = 0;
      for (int ax = 0; ax < 3; ++ax) {
        lo[ax] = static_cast<double>(b.lo[ax] + frame.off[ax]) * r - of[ax];
        hi[ax] = static_cast<double>(b.hi[ax] + 1 + frame.off[ax]) * r - of[ax];
        // A face can be entered only by a ray that crosses its plane outwards-in: a -a face of
        // some voxel of the brick when the origin is below the highest such plane, etc.
        if (hi[ax] - r >= -1e-6) facing |= static_cast<std::uint8_t>(1u << (2 * ax));
        if (lo[ax] + r <= 1e-6) facing |= static_cast<std::uint8_t>(1u << (2 * ax + 1));
        const double gap = lo[ax] > 0 ? lo[ax] : hi[ax] < 0 ? -hi[ax] : 0.0;
        d2 += gap * gap;
      }
      const std::uint8_t entry = b.free_faces & facing;
      if (!entry) continue;
      const double dist = std::sqrt(d2);
      rasterize(dm, lo, hi, kBrick == 1 ? corner_table[entry] : std::uint8_t{0xff},
                static_cast<float>(dist * (1 - 1e-5) - 1e-5), dist, reach * kBrick);
      ++st.depth_writes;
    }
    dm.finish();
  }
  // The cover bound, from the exact origin (the sample rays' geometry): a sample ray counts as
  // blocked when its bound plus a voxel diagonal (the blocking point is then outside v, which
  // holds the sample point) is below its length.
  thread_local CoverMap cm;
  cm.reset();
  {
    const double mu = 0.01 * r, add = std::sqrt(3.0) * r * 1.01 + 1e-4;
    for (const Solid& b : solids_) {
      double lo[3], hi[3];
      for (int ax = 0; ax < 3; ++ax) {
        lo[ax] = g.origin[ax] + b.lo[ax] * r - o[ax];
        hi[ax] = g.origin[ax] + (b.hi[ax] + 1) * r - o[ax];
      }
      cm.write(lo, hi, mu, add);
    }
  }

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
    return data[(static_cast<std::size_t>(idx[2]) * size.y() + idx[1]) * size.x() + idx[0]] == kOcc;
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
  // All 9 sample rays blocked at once: scaled by `lam` (< 1) about the origin, v's sample points
  // form a cube of half-edge 0.499 r lam around o + lam (c - o); when that cube, grown by 1 % of a
  // voxel, lies in occupied voxels other than v, each sample ray is (as in blockedAt) inside one
  // of them before its sample point, and the traversal, at most micrometres off the ray, is in
  // one of them there: every ray stops before v.
  const auto coneBlocked = [&](const Eigen::Vector3d& c_vox, double lam, const Eigen::Vector3i& v) {
    if (!(lam > 0.0 && lam < 0.999)) return false;
    const double h = 0.499 * lam + 0.01;
    int lo[3], hi[3];
    for (int ax = 0; ax < 3; ++ax) {
      const double x = o_vox[ax] + lam * (c_vox[ax] - o_vox[ax]);
      lo[ax] = static_cast<int>(std::floor(x - h));
      hi[ax] = static_cast<int>(std::floor(x + h));
      if (lo[ax] < 0 || hi[ax] >= size[ax] || hi[ax] - lo[ax] > 1) return false;
    }
    for (int k = lo[2]; k <= hi[2]; ++k)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int i = lo[0]; i <= hi[0]; ++i) {
          if (i == v.x() && j == v.y() && k == v.z()) return false;
          if (data[(static_cast<std::size_t>(k) * size.y() + j) * size.x() + i] != kOcc) return false;
        }
    return true;
  };
  // Where the segment o + t (q - o), t in [0, 1], runs through the box of voxel w: the middle of
  // that stretch as a fraction of the segment, or -1 when it misses.
  const auto midThrough = [&](const Eigen::Vector3d& q_vox, const long w[3]) {
    double t_in = 0.0, t_out = 1.0;
    for (int ax = 0; ax < 3; ++ax) {
      const double dd = q_vox[ax] - o_vox[ax];
      const double lo = static_cast<double>(w[ax]) - o_vox[ax], hi = lo + 1.0;
      if (dd == 0.0) {
        if (lo > 0.0 || hi < 0.0) return -1.0;
        continue;
      }
      double t1 = lo / dd, t2 = hi / dd;
      if (t1 > t2) std::swap(t1, t2);
      t_in = std::max(t_in, t1);
      t_out = std::min(t_out, t2);
    }
    return t_in < t_out ? 0.5 * (t_in + t_out) : -1.0;
  };
  // The cone test at the fractions where the ray to the centre runs through the middle of the
  // blocker w: the middle of its stretch in w's box, and where it meets each of w's mid-planes.
  const auto coneThrough = [&](const Eigen::Vector3d& c_vox, const long w[3], const Eigen::Vector3i& v, double hint_m,
                               double dist_c) {
    const double lam = midThrough(c_vox, w);
    if (lam > 0.0 && coneBlocked(c_vox, lam, v)) return true;
    // Where another ray met the blocker's surface (the ray to the centre may pass through a
    // neighbour of w in the same solid).
    if (hint_m > 0.0)
      for (const double k : {0.0, 0.4, -0.4})
        if (coneBlocked(c_vox, (hint_m + k * r) / dist_c, v)) return true;
    for (int ax = 0; ax < 3; ++ax) {
      const double dd = c_vox[ax] - o_vox[ax];
      if (std::fabs(dd) < 1e-9) continue;
      const double l = (static_cast<double>(w[ax]) + 0.5 - o_vox[ax]) / dd;
      if (std::fabs(l - lam) > 1e-3 && coneBlocked(c_vox, l, v)) return true;
    }
    return false;
  };
  const auto decode = [&](long idx, long w[3]) {
    w[0] = idx % size.x();
    const long q = idx / size.x();
    w[1] = q % size.y();
    w[2] = q / size.y();
  };

  double prev_hint = -1.0;  // where the previous voxel's rays were blocked, m
  long prev_blocker[3] = {-1, -1, -1};  // the voxel that blocked them
  bool have_blocker = false;
  for (std::size_t id = 0; id < index_.size(); ++id) {
    const Eigen::Vector3i& v = index_.voxel(id);
    const Eigen::Vector3d c = g.center(v);
    const double dist = (c - o).norm();  // as visibility3DReverse
    if (dist < min_range_m || dist > max_range_m) continue;
    ++st.in_range;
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
    // Every sample ray surely blocked before its sample point (the centre first: it fails first
    // for most visible voxels).
    {
      const double dc[3] = {c[0] - o[0], c[1] - o[1], c[2] - o[2]};
      const float box = cm.boxBound(dc, a);
      bool all = true;
      if (box == box) {  // one bound for all 9 directions: against the nearest sample point
        const double near = dist - std::sqrt(3.0) * a * (1 + 1e-9);
        all = near > 0 && static_cast<double>(box) < near * (1 - 1e-9);
      } else
      for (int smp = 0; smp < 9 && all; ++smp) {
        const double dd[3] = {smp == 0 ? c[0] - o[0] : c[0] + ((smp - 1) & 1 ? a : -a) - o[0],
                              smp == 0 ? c[1] - o[1] : c[1] + ((smp - 1) & 2 ? a : -a) - o[1],
                              smp == 0 ? c[2] - o[2] : c[2] + ((smp - 1) & 4 ? a : -a) - o[2]};
        const double bound = cm.query(dd);
        all = bound * bound < (dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2]) * (1 - 1e-9);
      }
      if (all) {
        ++st.hidden_cover;
        continue;
      }
    }
    const Eigen::Vector3d c_vox = (c - g.origin).cwiseProduct(inv_r);
    // The previous voxel's blocker, where the ray to this centre runs through it.
    if (have_blocker && prev_hint > 0.0 && coneThrough(c_vox, prev_blocker, v, prev_hint, dist)) {
      ++st.hidden_cone;
      continue;
    }
    bool visible = false, cone_tried = false;
    double hint = prev_hint;
    const std::size_t casts0 = st.casts;
    // The set is the same whichever sample ray shows the voxel, so the likeliest go first. A ray
    // to a sample point enters the voxel by the face it crosses last; a point just inside the
    // face towards the origin on one axis and at the far side on the others is entered by that
    // face, so for each free face towards the origin (the axis the view runs most along first)
    // that corner goes first (a far floor voxel's centre ray passes through the floor before it,
    // its far upper corner does not), then the centre, then the other corners.
    int order[9];
    int n_order = 0;
    if (first_sample) {  // the reference's order: the first sample that shows the voxel is its own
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
    const long v_lin = static_cast<long>(g.index(v));
    bool hidden = false;
    int shown_by = -1;
    for (int k = 0; k < 9 && !visible && !hidden; ++k) {
      const int s = order[k];
      shown_by = s;
      const Eigen::Vector3d p = s == 0 ? c
                                       : Eigen::Vector3d(c + Eigen::Vector3d((s - 1) & 1 ? a : -a, (s - 1) & 2 ? a : -a,
                                                                             (s - 1) & 4 ? a : -a));
      const Eigen::Vector3d d = p - o;
      const double len = d.norm();
      if (len <= 0) break;
      if (probe(d, len, hint, v)) {
        ++st.proven_blocked;
        continue;
      }
      // As visibility3DReverse: cast towards p with range len + r (the caster's direction is d / len).
      const Eigen::Vector3d dir = d / len;
      ++st.casts;
      long hit_lin = kWalkTie;
      DdaRay ray;
      if (ddaSetup(frame, dir, ray)) {
        const double start = static_cast<double>(dm.query(ray.d));
        hit_lin = ddaWalk(frame, dist_.data(), ray, start > 0.0 ? start : 0.0, len + r, st.walk_steps);

        if (hit_lin == kWalkResumeTie) hit_lin = ddaWalk(frame, dist_.data(), ray, 0.0, len + r, st.walk_steps);
      }
      long w[3];
      if (hit_lin >= 0) {
        if (hit_lin == v_lin) {
          visible = true;
          break;
        }
        decode(hit_lin, w);
      } else {
        ++st.exact_casts;
        const auto hit = fan.cast(dir, len + r);
        if (hit.kind != raycast::HitKind::Occupied) continue;
        if (hit.voxel == v) {
          visible = true;
          break;
        }
        for (int ax = 0; ax < 3; ++ax) w[ax] = hit.voxel[ax];
      }
      const Eigen::Vector3d wc = g.center(Eigen::Vector3i(static_cast<int>(w[0]), static_cast<int>(w[1]), static_cast<int>(w[2])));
      hint = (wc - o).norm();
      for (int ax = 0; ax < 3; ++ax) prev_blocker[ax] = w[ax];
      have_blocker = true;
      if (!cone_tried) {
        cone_tried = true;
        if (coneThrough(c_vox, w, v, hint, dist)) hidden = true;
      }
    }
    if (hidden) ++st.hidden_cone;
    prev_hint = visible ? -1.0 : hint;
    if (visible) {
      st.casts_visible += st.casts - casts0;
      seen.set(id);
      if (first_sample) (*first_sample)[id] = static_cast<std::int8_t>(shown_by);
      ++st.visible;
    }
  }
  if (stats) *stats = st;
  return seen;
}

}  // namespace ess::pk
