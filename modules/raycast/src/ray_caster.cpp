// The dense-grid ray caster: Amanatides-Woo traversal mirroring OctoMap's castRay step by step
// (same voxel borders, same tie rule), on the flat byte grid of a StateGrid.
//
// Bit-compatible with castRay: the origin and direction are rounded to float and the direction is
// normalized in float as OctoMap's point3d does, and tMax, tDelta and the centre distance use
// castRay's expressions, so both visit the same voxels, even on exact ties (rays from voxel centres
// along diagonals) where castRay's tie rule decides: the axis with the smaller t steps first, on
// equal t the higher axis (z before y before x).
//
// Tests for each next voxel, in this order: leaving the grid (LeftMap), the distance from the
// origin to the voxel's centre (MaxRange when above max_range_m, as castRay), the state byte
// (Occupied; Unknown only with stop_at_unknown). The origin voxel is tested first, without range.
//
// Speed: the walk runs in a fast phase while the entry distance t of the next voxel stays below
//   t_fast = min(t_exit_grid - eps, max_range - res * sqrt(3)),
// where neither the bounds nor the range test can fire (a voxel entered at distance t has its
// centre within t + res * sqrt(3) / 2), so the fast phase has no bounds or range checks at all: a
// linear index moved by per-axis signed strides and one byte test against a mask (Occupied = 1,
// Unknown = 2; mask 1 or 3). Past t_fast a slow loop with exact per-axis bounds and the exact
// centre distance finishes the ray (typically one or two voxels). The fast phase itself is done in
// branch-free "rounds" along the major axis (see rounds() below), since a branchy DDA spends most
// of its time on mispredicted axis choices; a scalar branchy loop covers builds without SSE2 (or
// with -DESS_RAYCAST_SCALAR, which the tests can use to check that path). On the default factory
// at 0.1 m the rounds gave about +20 % over the branchy loop; the byte grid is read in place, with
// no derived structure, so the grid may change between calls.
//
// castMany runs the rounds of several rays side by side in SIMD lanes: rays are grouped by major
// axis (so that the lanes share the tie rules), and each group runs 8 (AVX-512), 4 (AVX2) or 2
// (SSE2) rays until one of them meets a blocking voxel (finished in place) or reaches t_fast
// (finished by the scalar code); the freed lane takes the group's next ray. The lanes perform the
// scalar rounds' IEEE operations, so castMany returns exactly what cast() returns. With AVX-512
// (castManyQueued8) the rays are also set up 8 at a time in vector registers and wait in a queue
// per major axis, from which freed lanes are refilled inside the lanes' loop, so the lanes' state
// stays in registers from one ray to the next. Measured on the benchmark's 2.6 M factory rays (AMD
// EPYC, quiet, same run): the lanes 1.37x one ray at a time, raycast.ratio 19.6-20.5 in five runs;
// with the vector set-up and the queue 0.258 s instead of 0.352 s, raycast.ratio 27.5. Tried and
// not kept: AVX2 gathers for the voxel bytes (1.5x slower than scalar loads), software prefetch
// along the ray, transparent huge pages for the grid, a 1-bit occupancy copy of the grid (no gain:
// the lanes are not limited by the grid's footprint), keeping hit lanes parked until several have
// hit (slower: idle lanes), tiled ray orders (5 %), 32-bit voxel indices read two per load (5 %
// slower), writing the hits in batches away from the lanes (no gain), the round's indices read
// back from memory instead of extracted from the registers (no gain).
//
// Origins outside the grid: the ray is clipped to the grid box (slab test) and starts in the voxel
// where it enters; that entry voxel is tested like any next voxel (range, then state), ranges stay
// measured from the true origin, and a ray that misses the box is LeftMap. (castRay would walk the
// unknown space outside instead: with stop_at_unknown it stops at once.)
#include "ess/raycast/ray_caster.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#if defined(__SSE2__) && !defined(ESS_RAYCAST_SCALAR)
#include <emmintrin.h>
#endif

namespace ess::raycast {

namespace {
std::atomic<int> g_max_lanes{8};  // detail::setCastManyLanes
}  // namespace

int detail::setCastManyLanes(int lanes) { return g_max_lanes.exchange(lanes); }

void RayCaster::castMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                         const CastQuery& query, std::vector<RayHit>& out) const {
  out.resize(directions.size());
  for (std::size_t i = 0; i < directions.size(); ++i)
    out[i] = cast(origin, directions[i].cast<double>(), query);
}

namespace {

constexpr std::uint8_t kOccupiedBit = static_cast<std::uint8_t>(VoxelState::Occupied);  // 1
constexpr std::uint8_t kUnknownBit = static_cast<std::uint8_t>(VoxelState::Unknown);    // 2
constexpr double kSqrt3 = 1.7320508075688772;

// Per-grid constants of one call.
struct Grid {
  const std::uint8_t* data;
  long n[3];       // voxels per axis
  long off[3];     // origin / resolution: grid voxel 0 has OctoMap key off + 32768
  long stride[3];  // index strides of +1 steps
  double res, inv_res;
  double inv_nx, inv_ny;
  double lo[3], hi[3];  // the grid box, m

  explicit Grid(const StateGrid& g) {
    const auto& ge = g.geometry();
    data = g.data().data();
    res = ge.resolution;
    inv_res = 1.0 / res;  // as OctoMap's resolution_factor
    for (int a = 0; a < 3; ++a) {
      n[a] = ge.size[a];
      off[a] = std::lround(ge.origin[a] / res);
      lo[a] = static_cast<double>(off[a]) * res;
      hi[a] = static_cast<double>(off[a] + n[a]) * res;
    }
    stride[0] = 1;
    stride[1] = n[0];
    stride[2] = n[0] * n[1];
    inv_nx = 1.0 / static_cast<double>(std::max(n[0], 1L));
    inv_ny = 1.0 / static_cast<double>(std::max(n[1], 1L));
  }
  // OctoMap's coordToKey without the 32768: floor(coordinate * resolution_factor).
  long voxelOf(double p, int a) const { return static_cast<long>(std::floor(p * inv_res)) - off[a]; }
  // OctoMap's keyToCoord: (key - 32768 + 0.5) * resolution.
  double center(long v, int a) const { return (static_cast<double>(v + off[a]) + 0.5) * res; }
  // Squared distance origin -> voxel centre as castRay computes it: float centre minus float
  // origin, squared in float, summed in double.
  double dist2(const long v[3], const float o[3]) const {
    double s = 0.0;
    for (int a = 0; a < 3; ++a) {
      const float e = static_cast<float>(center(v[a], a)) - o[a];
      s += e * e;
    }
    return s;
  }
  bool inside(const long v[3]) const {
    return v[0] >= 0 && v[0] < n[0] && v[1] >= 0 && v[1] < n[1] && v[2] >= 0 && v[2] < n[2];
  }
  long index(const long v[3]) const { return v[0] + v[1] * stride[1] + v[2] * stride[2]; }
  // Grid index -> voxel, for an index inside the grid (no integer division: a double quotient
  // corrected by one).
  void decode(long idx, long v[3]) const {
    long q = static_cast<long>(static_cast<double>(idx) * inv_nx);
    if (q * n[0] > idx) --q;
    else if ((q + 1) * n[0] <= idx) ++q;
    long k = static_cast<long>(static_cast<double>(q) * inv_ny);
    if (k * n[1] > q) --k;
    else if ((k + 1) * n[1] <= q) ++k;
    v[0] = idx - q * n[0];
    v[1] = q - k * n[1];
    v[2] = k;
  }
};

inline RayHit makeHit(HitKind kind, const long v[3], double range) {
  RayHit h;
  h.kind = kind;
  h.voxel = Eigen::Vector3i(static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]));
  h.range_m = static_cast<float>(range);
  return h;
}

inline HitKind kindOf(std::uint8_t s) { return (s & kOccupiedBit) ? HitKind::Occupied : HitKind::Unknown; }

// What all rays of one call share: the grid, the origin, the query.
struct Ray {
  const Grid* g;
  float o[3];          // the origin rounded to float (OctoMap's point3d)
  bool limited;        // max_range > 0 (OctoMap: max_range <= 0 means unlimited)
  double max_r2;
  double t_fast_range; // max_range - res * sqrt(3), or +inf
  std::uint8_t mask;   // state bits that stop the ray
  // The origin voxel (castMany computes it once).
  long ov[3];
  bool o_inside;
  std::uint8_t o_state;
  double border[3][2];  // castRay's first borders per axis: [a][0] step -1, [a][1] step +1

  Ray(const Grid& grid, const Eigen::Vector3d& origin, const CastQuery& q) : g(&grid) {
    for (int a = 0; a < 3; ++a) o[a] = static_cast<float>(origin[a]);
    limited = q.max_range_m > 0.0;
    max_r2 = q.max_range_m * q.max_range_m;
    t_fast_range = limited ? q.max_range_m - grid.res * kSqrt3 : std::numeric_limits<double>::infinity();
    mask = q.stop_at_unknown ? (kOccupiedBit | kUnknownBit) : kOccupiedBit;
    for (int a = 0; a < 3; ++a) ov[a] = grid.voxelOf(o[a], a);
    o_inside = grid.inside(ov);
    o_state = o_inside ? grid.data[grid.index(ov)] : 0;
    for (int a = 0; a < 3; ++a) {
      border[a][0] = grid.center(ov[a], a) + static_cast<double>(-1 * grid.res * 0.5);
      border[a][1] = grid.center(ov[a], a) + static_cast<double>(1 * grid.res * 0.5);
    }
  }
};

// Traversal state between voxels: `v` / `idx` the current (already tested) voxel, t_max the
// distances at which the ray leaves it per axis.
struct Trav {
  long v[3];
  long idx;
  double t_max[3], t_delta[3];
  long sstride[3];  // signed index strides of one step per axis
  int step[3];
  double t_fast;    // below this entry distance no bounds or range check can fire
};

// Tests the origin (or entry) voxel and prepares the traversal. Returns false with `out` set when
// the ray ends there.
bool setup(const Ray& r, float fx, float fy, float fz, Trav& s, RayHit& out) {
  const Grid& g = *r.g;
  const float* o = r.o;
  long* v = s.v;
  for (int a = 0; a < 3; ++a) v[a] = r.ov[a];
  // octomath::Vector3::normalized(): float squares summed in float, length divided in float.
  const float norm_sq = fx * fx + fy * fy + fz * fz;
  const double norm = std::sqrt(static_cast<double>(norm_sq));
  if (r.o_inside) {
    if (r.o_state & r.mask) return out = makeHit(kindOf(r.o_state), v, 0.0), false;
    if (!(norm > 0.0)) return out = makeHit(HitKind::MaxRange, v, 0.0), false;  // no direction (castRay: false)
  } else if (!(norm > 0.0) || g.n[0] <= 0 || g.n[1] <= 0 || g.n[2] <= 0) {
    return out = makeHit(HitKind::LeftMap, v, 0.0), false;  // no direction, or an empty grid
  }
  const float fnorm = static_cast<float>(norm);
  const double d[3] = {fx / fnorm, fy / fnorm, fz / fnorm};

  double border[3][2];
  if (r.o_inside) {
    for (int a = 0; a < 3; ++a) {
      border[a][0] = r.border[a][0];
      border[a][1] = r.border[a][1];
    }
  } else {
    // Slab test against the grid box; enter at the first voxel on the ray.
    double t_near = 0.0, t_far = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) {
        if (o[a] < g.lo[a] || o[a] >= g.hi[a]) return out = makeHit(HitKind::LeftMap, v, 0.0), false;
        continue;
      }
      double t1 = (g.lo[a] - o[a]) / d[a], t2 = (g.hi[a] - o[a]) / d[a];
      if (t1 > t2) std::swap(t1, t2);
      t_near = std::max(t_near, t1);
      t_far = std::min(t_far, t2);
    }
    if (t_near > t_far) return out = makeHit(HitKind::LeftMap, v, 0.0), false;
    for (int a = 0; a < 3; ++a) v[a] = std::clamp(g.voxelOf(o[a] + t_near * d[a], a), 0L, g.n[a] - 1);
    const double r2 = g.dist2(v, o);
    if (r.limited && r2 > r.max_r2) return out = makeHit(HitKind::MaxRange, v, std::sqrt(r2)), false;
    const std::uint8_t st = g.data[g.index(v)];
    if (st & r.mask) return out = makeHit(kindOf(st), v, std::sqrt(r2)), false;
    for (int a = 0; a < 3; ++a) {
      border[a][0] = g.center(v[a], a) + static_cast<double>(-1 * g.res * 0.5);
      border[a][1] = g.center(v[a], a) + static_cast<double>(1 * g.res * 0.5);
    }
  }

  // As castRay: border = centre + step * res / 2, tMax = (border - origin) / direction,
  // tDelta = res / |direction|.
  double t_exit = std::numeric_limits<double>::max();
  for (int a = 0; a < 3; ++a) {
    if (d[a] != 0.0) {
      const bool up = d[a] > 0.0;
      s.step[a] = up ? 1 : -1;
      s.t_max[a] = (border[a][up] - o[a]) / d[a];
      s.t_delta[a] = g.res / std::fabs(d[a]);
      // Where the ray leaves the grid box in this axis (no need for castRay's exact expression:
      // t_fast keeps a margin).
      const double far = up ? g.hi[a] - o[a] : o[a] - g.lo[a];
      t_exit = std::min(t_exit, far * s.t_delta[a] * g.inv_res);
    } else {
      s.step[a] = 0;
      s.t_max[a] = std::numeric_limits<double>::max();
      s.t_delta[a] = std::numeric_limits<double>::max();
    }
    s.sstride[a] = s.step[a] * g.stride[a];
  }
  s.t_fast = std::min(t_exit - 1e-6 * g.res, r.t_fast_range);
  s.idx = g.index(v);
  return true;
}

// The exact end of a ray from any state: bounds, then range, then state, per voxel.
RayHit slowLoop(const Ray& r, Trav& s) {
  const Grid& g = *r.g;
  long* v = s.v;
  double* t_max = s.t_max;
  for (;;) {
    int dim;
    if (t_max[0] < t_max[1])
      dim = t_max[0] < t_max[2] ? 0 : 2;
    else
      dim = t_max[1] < t_max[2] ? 1 : 2;
    t_max[dim] += s.t_delta[dim];
    v[dim] += s.step[dim];
    s.idx += s.sstride[dim];
    if (v[dim] < 0 || v[dim] >= g.n[dim]) return makeHit(HitKind::LeftMap, v, std::sqrt(g.dist2(v, r.o)));
    const double r2 = g.dist2(v, r.o);
    if (r.limited && r2 > r.max_r2) return makeHit(HitKind::MaxRange, v, std::sqrt(r2));
    const std::uint8_t st = g.data[s.idx];
    if (st & r.mask) return makeHit(kindOf(st), v, std::sqrt(r2));
  }
}

#if defined(__SSE2__) && !defined(ESS_RAYCAST_SCALAR)
// Branch-free rounds along the major axis M (the smallest tDelta). Between two crossings of M,
// each minor axis crosses at most once (its tDelta is not smaller), so a round is: the minor steps
// whose crossing comes before M's in castRay's order (smaller t; on equal t the higher axis
// first), in that order, then the step in M. A round tests its up to three new voxels at once,
// and the axis decisions are SSE2 compare masks instead of branches. Every t is computed with the
// same additions as the scalar loop, so the voxel sequence is identical.
//
// The first `sure` rounds (those whose M crossing is certainly below t_fast, with a margin of one
// tDelta against rounding) run without any stop test. A minor axis can be due twice in one round
// only through rounding when its tDelta (nearly) equals M's; rays where that is possible test for
// it every round (kGuard).
//
// Returns true with `out` set on a hit; otherwise leaves `s` where the scalar code takes over:
// before the round whose M crossing reaches t_fast, or before a round with a minor axis due twice.
template <int M, bool kGuard>
bool rounds(const Ray& r, Trav& s, RayHit& out) {
  constexpr int A = M == 0 ? 1 : 0;  // the minor axes, A < B
  constexpr int B = M == 2 ? 1 : 2;
  const std::uint8_t* const data = r.g->data;
  const std::uint8_t mask = r.mask;
  __m128d tM = _mm_set_sd(s.t_max[M]), tA = _mm_set_sd(s.t_max[A]), tB = _mm_set_sd(s.t_max[B]);
  const __m128d dM = _mm_set_sd(s.t_delta[M]), dA = _mm_set_sd(s.t_delta[A]), dB = _mm_set_sd(s.t_delta[B]);
  const __m128d tf = _mm_set_sd(s.t_fast);
  const long sM = s.sstride[M], sA = s.sstride[A], sB = s.sstride[B];
  const long start = s.idx;
  long idx = start;
  // "t comes before M's crossing": smaller, or equal when the minor axis is the higher one.
  const auto beforeM = [&](__m128d t, bool higher) { return higher ? _mm_cmple_sd(t, tM) : _mm_cmplt_sd(t, tM); };
  // One round; false when it stops (the round is then not taken).
  const auto round = [&](bool checked) {
    const __m128d eA = beforeM(tA, A > M), eB = beforeM(tB, B > M);
    const __m128d nA = _mm_add_sd(tA, _mm_and_pd(eA, dA)), nB = _mm_add_sd(tB, _mm_and_pd(eB, dB));
    if (checked) {
      __m128d stop = _mm_cmpge_sd(tM, tf);
      if (kGuard) stop = _mm_or_pd(stop, _mm_or_pd(beforeM(nA, A > M), beforeM(nB, B > M)));
      if (_mm_movemask_pd(stop) & 1) return false;
    }
    const long mA = _mm_cvtsi128_si64(_mm_castpd_si128(eA));  // 0 or -1
    const long mB = _mm_cvtsi128_si64(_mm_castpd_si128(eB));
    const long a_first = _mm_cvtsi128_si64(_mm_castpd_si128(_mm_cmplt_sd(tA, tB)));  // equal t: B first
    const long fA = mA & (a_first | ~mB);  // A's step is the round's first
    const long fB = mB & ~fA;
    const long v1 = idx + (sA & fA) + (sB & fB);  // after the first minor step (idx when none)
    const long v2 = idx + (sA & mA) + (sB & mB);  // after both (v1 when at most one)
    const long v3 = v2 + sM;                      // after the step in M
    if ((data[v1] | data[v2] | data[v3]) & mask) {
      // idx itself is not blocking, so the first blocking one of v1, v2, v3 is the hit.
      const long h = (data[v1] & mask) ? v1 : (data[v2] & mask) ? v2 : v3;
      r.g->decode(h, s.v);
      out = makeHit(kindOf(data[h]), s.v, std::sqrt(r.g->dist2(s.v, r.o)));
      idx = -1;
      return false;
    }
    idx = v3;
    tA = nA;
    tB = nB;
    tM = _mm_add_sd(tM, dM);
    return true;
  };
  if (!kGuard) {
    const double span = (s.t_fast - s.t_max[M]) / s.t_delta[M];
    for (long sure = span > 2.0 ? static_cast<long>(span) - 1 : 0; sure > 0; --sure)
      if (!round(false)) return true;  // only a hit stops an unchecked round
  }
  while (round(true)) {
  }
  if (idx < 0) return true;
  if (idx != start) r.g->decode(idx, s.v);
  s.idx = idx;
  s.t_max[M] = _mm_cvtsd_f64(tM);
  s.t_max[A] = _mm_cvtsd_f64(tA);
  s.t_max[B] = _mm_cvtsd_f64(tB);
  return false;
}

template <int M>
bool roundsFor(const Ray& r, Trav& s, RayHit& out) {
  constexpr int A = M == 0 ? 1 : 0;
  constexpr int B = M == 2 ? 1 : 2;
  // Two crossings of a minor axis in one round need its tDelta within rounding (a few ulps of the
  // largest t) of M's; otherwise the round structure holds by itself.
  const double slack = 1e-12 * (std::fabs(s.t_fast) + s.t_delta[A] + s.t_delta[B]);
  const bool guard = s.t_delta[A] - s.t_delta[M] <= slack || s.t_delta[B] - s.t_delta[M] <= slack;
  return guard ? rounds<M, true>(r, s, out) : rounds<M, false>(r, s, out);
}
#endif

// The fast phase up to s.t_fast: true with `out` set on a hit, else false with `s` at the first
// voxel whose exit reaches s.t_fast (v, idx and t_max consistent).
bool fastPhase(const Ray& r, Trav& s, RayHit& out) {
#if defined(__SSE2__) && !defined(ESS_RAYCAST_SCALAR)
  {
    const double* d = s.t_delta;
    const bool hit = (d[0] <= d[1] && d[0] <= d[2]) ? roundsFor<0>(r, s, out)
                     : d[1] <= d[2]                  ? roundsFor<1>(r, s, out)
                                                     : roundsFor<2>(r, s, out);
    if (hit) return true;
  }
#endif
  // Scalar fast loop (the whole fast phase without SSE2; after rounds() at most a few steps).
  const Grid& g = *r.g;
  const std::uint8_t* const data = g.data;
  const std::uint8_t mask = r.mask;
  const double t_fast = s.t_fast;
  double tx = s.t_max[0], ty = s.t_max[1], tz = s.t_max[2];
  const double ddx = s.t_delta[0], ddy = s.t_delta[1], ddz = s.t_delta[2];
  const long sx = s.sstride[0], sy = s.sstride[1], sz = s.sstride[2];
  const long start = s.idx;
  long idx = start;
  bool hit = false;
  for (;;) {
    if (tx < ty) {
      if (tx < tz) {
        if (tx >= t_fast) break;
        tx += ddx;
        idx += sx;
      } else {
        if (tz >= t_fast) break;
        tz += ddz;
        idx += sz;
      }
    } else {
      if (ty < tz) {
        if (ty >= t_fast) break;
        ty += ddy;
        idx += sy;
      } else {
        if (tz >= t_fast) break;
        tz += ddz;
        idx += sz;
      }
    }
    if (data[idx] & mask) {
      hit = true;
      break;
    }
  }
  if (idx != start) g.decode(idx, s.v);  // inside the grid
  if (hit) return out = makeHit(kindOf(data[idx]), s.v, std::sqrt(g.dist2(s.v, r.o))), true;
  s.idx = idx;
  s.t_max[0] = tx;
  s.t_max[1] = ty;
  s.t_max[2] = tz;
  return false;
}

// Fast phase, then the slow loop.
RayHit traverse(const Ray& r, Trav& s) {
  RayHit out;
  if (fastPhase(r, s, out)) return out;
  return slowLoop(r, s);
}

inline RayHit castOne(const Ray& r, float fx, float fy, float fz) {
  Trav s;
  RayHit out;
  if (!setup(r, fx, fy, fz, s, out)) return out;
  return traverse(r, s);
}

#if defined(__SSE2__) && !defined(ESS_RAYCAST_SCALAR)
// ---- Two rays at once (castMany) ---------------------------------------------------------------
// The round of rounds() is latency-bound: each minor axis's t is a compare-and-add chain through
// the round. Two rays with the same major axis M run their rounds side by side in the two lanes of
// SSE2 registers: the same IEEE operations as the scalar rounds (so the same voxels), half the
// floating-point instructions per ray, and twice the independent work per cycle. A lane stops at
// the first round that could hit or reaches t_fast; that ray is finished by the scalar code from
// the lane's state (traverse(), which redoes the stopped round) and the lane takes the next ray.
template <int M>
struct LanePair {
  Trav s[2];
  std::size_t ray[2];
  int busy = 0;  // lanes in use: bit 0, bit 1
};

// Runs both lanes until one of them hits or stops. A hit is written to `out` and its lane freed;
// the state of the other lanes is written back; returns the stopped lanes (to finish with the
// scalar code).
template <int M>
int runPair(const Ray& r, LanePair<M>& P, RayHit* out) {
  constexpr int A = M == 0 ? 1 : 0;  // the minor axes, A < B
  constexpr int B = M == 2 ? 1 : 2;
  const std::uint8_t* const data = r.g->data;
  const std::uint8_t mask = r.mask;
  Trav& s0 = P.s[0];
  Trav& s1 = P.s[1];
  __m128d tM = _mm_set_pd(s1.t_max[M], s0.t_max[M]);
  __m128d tA = _mm_set_pd(s1.t_max[A], s0.t_max[A]);
  __m128d tB = _mm_set_pd(s1.t_max[B], s0.t_max[B]);
  const __m128d dM = _mm_set_pd(s1.t_delta[M], s0.t_delta[M]);
  const __m128d dA = _mm_set_pd(s1.t_delta[A], s0.t_delta[A]);
  const __m128d dB = _mm_set_pd(s1.t_delta[B], s0.t_delta[B]);
  const __m128d tf = _mm_set_pd(s1.t_fast, s0.t_fast);
  const __m128i sM = _mm_set_epi64x(s1.sstride[M], s0.sstride[M]);
  const __m128i sA = _mm_set_epi64x(s1.sstride[A], s0.sstride[A]);
  const __m128i sB = _mm_set_epi64x(s1.sstride[B], s0.sstride[B]);
  __m128i idx = _mm_set_epi64x(s1.idx, s0.idx);
  int stopped, hit = 0;
  for (;;) {
    // As the checked round of rounds(): a round whose M crossing reaches t_fast is not taken.
    const int st = _mm_movemask_pd(_mm_cmpge_pd(tM, tf));
    if (st) {
      stopped = st;
      break;
    }
    const __m128d eA = A > M ? _mm_cmple_pd(tA, tM) : _mm_cmplt_pd(tA, tM);
    const __m128d eB = B > M ? _mm_cmple_pd(tB, tM) : _mm_cmplt_pd(tB, tM);
    const __m128d a_first = _mm_cmplt_pd(tA, tB);           // equal t: B (the higher axis) first
    const __m128d fA = _mm_andnot_pd(_mm_andnot_pd(a_first, eB), eA);  // A's step is the first
    const __m128d fB = _mm_andnot_pd(fA, eB);
    const __m128i ieA = _mm_castpd_si128(eA), ieB = _mm_castpd_si128(eB);
    const __m128i ifA = _mm_castpd_si128(fA), ifB = _mm_castpd_si128(fB);
    const __m128i i1 = _mm_add_epi64(idx, _mm_add_epi64(_mm_and_si128(ifA, sA), _mm_and_si128(ifB, sB)));
    const __m128i i2 = _mm_add_epi64(idx, _mm_add_epi64(_mm_and_si128(ieA, sA), _mm_and_si128(ieB, sB)));
    const __m128i i3 = _mm_add_epi64(i2, sM);
    const long a1 = _mm_cvtsi128_si64(i1), b1 = _mm_cvtsi128_si64(_mm_unpackhi_epi64(i1, i1));
    const long a2 = _mm_cvtsi128_si64(i2), b2 = _mm_cvtsi128_si64(_mm_unpackhi_epi64(i2, i2));
    const long a3 = _mm_cvtsi128_si64(i3), b3 = _mm_cvtsi128_si64(_mm_unpackhi_epi64(i3, i3));
    const unsigned h0 = (data[a1] | data[a2] | data[a3]) & mask;
    const unsigned h1 = (data[b1] | data[b2] | data[b3]) & mask;
    if (h0 | h1) {
      // The first blocking voxel of the round is the hit (the current voxel is not blocking).
      const Grid& g = *r.g;
      if (h0) {
        const long h = (data[a1] & mask) ? a1 : (data[a2] & mask) ? a2 : a3;
        g.decode(h, s0.v);
        out[P.ray[0]] = makeHit(kindOf(data[h]), s0.v, std::sqrt(g.dist2(s0.v, r.o)));
      }
      if (h1) {
        const long h = (data[b1] & mask) ? b1 : (data[b2] & mask) ? b2 : b3;
        g.decode(h, s1.v);
        out[P.ray[1]] = makeHit(kindOf(data[h]), s1.v, std::sqrt(g.dist2(s1.v, r.o)));
      }
      stopped = 0;
      hit = (h0 ? 1 : 0) | (h1 ? 2 : 0);
      break;
    }
    tA = _mm_add_pd(tA, _mm_and_pd(eA, dA));
    tB = _mm_add_pd(tB, _mm_and_pd(eB, dB));
    tM = _mm_add_pd(tM, dM);
    idx = i3;
  }
  alignas(16) double t[3][2];
  alignas(16) long ix[2];
  _mm_store_pd(t[0], tM);
  _mm_store_pd(t[1], tA);
  _mm_store_pd(t[2], tB);
  _mm_store_si128(reinterpret_cast<__m128i*>(ix), idx);
  P.busy &= ~hit;
  for (int l = 0; l < 2; ++l) {
    Trav& s = P.s[l];
    s.t_max[M] = t[0][l];
    s.t_max[A] = t[1][l];
    s.t_max[B] = t[2][l];
    s.idx = ix[l];
  }
  return stopped;
}

// Finishes the ray of lane l with the scalar code from the lane's state.
template <int M>
void finishLane(const Ray& r, LanePair<M>& P, int l, RayHit* out) {
  Trav& s = P.s[l];
  r.g->decode(s.idx, s.v);
  out[P.ray[l]] = traverse(r, s);
  P.busy &= ~(1 << l);
}

// Adds a set-up ray to the pair of its major axis; runs the pair while both lanes are busy.
template <int M>
void addRay(const Ray& r, LanePair<M>& P, const Trav& s, std::size_t ray, RayHit* out) {
  const int l = (P.busy & 1) ? 1 : 0;
  P.s[l] = s;
  P.ray[l] = ray;
  P.busy |= 1 << l;
  while (P.busy == 3) {
    const int stopped = runPair(r, P, out);
    for (int k = 0; k < 2; ++k)
      if (stopped & (1 << k)) finishLane(r, P, k, out);
  }
}

template <int M>
void drain(const Ray& r, LanePair<M>& P, RayHit* out) {
  for (int k = 0; k < 2; ++k)
    if (P.busy & (1 << k)) finishLane(r, P, k, out);
}

// Does this ray need the scalar rounds' guard (a minor tDelta within rounding of M's)?
bool needsGuard(const Trav& s, int M) {
  const int A = M == 0 ? 1 : 0, B = M == 2 ? 1 : 2;
  const double slack = 1e-12 * (std::fabs(s.t_fast) + s.t_delta[A] + s.t_delta[B]);
  return s.t_delta[A] - s.t_delta[M] <= slack || s.t_delta[B] - s.t_delta[M] <= slack;
}

// Each ray into the lane set of its main axis M (q0, q1, q2: add(q, s, i)); a ray that needs the
// guard is cast alone; then every set is drained (drain(q)). The pair and the wide lanes share it.
template <class Q0, class Q1, class Q2, class Add, class Drain>
inline void sortIntoLanes(const Ray& r, const std::vector<Eigen::Vector3f>& dirs, RayHit* out, Q0& q0, Q1& q1, Q2& q2, Add add,
                          Drain drain) {
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    Trav s;
    if (!setup(r, dirs[i].x(), dirs[i].y(), dirs[i].z(), s, out[i])) continue;
    const double* d = s.t_delta;
    const int M = (d[0] <= d[1] && d[0] <= d[2]) ? 0 : d[1] <= d[2] ? 1 : 2;
    if (needsGuard(s, M)) {
      out[i] = traverse(r, s);
      continue;
    }
    if (M == 0) add(q0, s, i);
    else if (M == 1) add(q1, s, i);
    else add(q2, s, i);
  }
  drain(q0);
  drain(q1);
  drain(q2);
}

void castManyPaired(const Ray& r, const std::vector<Eigen::Vector3f>& dirs, RayHit* out) {
  LanePair<0> p0;
  LanePair<1> p1;
  LanePair<2> p2;
  sortIntoLanes(r, dirs, out, p0, p1, p2, [&](auto& q, const Trav& s, std::size_t i) { addRay(r, q, s, i, out); },
                [&](auto& q) { drain(r, q, out); });
}
#endif


#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(ESS_RAYCAST_SCALAR) && \
    !defined(ESS_RAYCAST_NO_AVX)
#define ESS_RAYCAST_WIDE 1
// ---- Four or eight rays at once (castMany, AVX2 / AVX-512 where the CPU has them) ---------------
// As the pair above with the lanes of 256-bit (AVX2, 4 rays) or 512-bit (AVX-512, 8 rays)
// registers. Only runLanes() uses those instructions; it is compiled for them (without FMA, so that
// nothing is contracted and the arithmetic stays castRay's) and only called when the CPU reports
// them. The lanes' state lives in arrays (one per quantity, a slot per lane) between runs.
template <int M, int L>
struct Lanes {
  alignas(64) double tM[L], tA[L], tB[L], dM[L], dA[L], dB[L], tf[L];
  alignas(64) long idx[L], sM[L], sA[L], sB[L];
  std::size_t ray[L];
  unsigned busy = 0;  // lanes in use, one bit each
  // The indices of the last round's voxels per lane (v1, v2, v3 of rounds()), kept by runLanes.
  alignas(64) long v[3][L];
};

// Runs all lanes (all busy) until at least one of them meets a blocking voxel (returned in *hit,
// its round's voxels in Q.v) or reaches t_fast (returned); writes the lanes' state back.
template <int M, int L>
unsigned runLanes(const Ray& r, Lanes<M, L>& Q, unsigned* hit);

}  // namespace
}  // namespace ess::raycast
#include <immintrin.h>
namespace ess::raycast {
namespace {

#pragma GCC push_options
#pragma GCC target("avx2")
template <>
unsigned runLanes<0, 4>(const Ray& r, Lanes<0, 4>& Q, unsigned* hit);
template <>
unsigned runLanes<1, 4>(const Ray& r, Lanes<1, 4>& Q, unsigned* hit);
template <>
unsigned runLanes<2, 4>(const Ray& r, Lanes<2, 4>& Q, unsigned* hit);

template <int M>
unsigned runLanes4(const Ray& r, Lanes<M, 4>& Q, unsigned* hit_out) {
  constexpr int A = M == 0 ? 1 : 0;
  constexpr int B = M == 2 ? 1 : 2;
  const std::uint8_t* const data = r.g->data;
  const unsigned mask = r.mask;
  __m256d tM = _mm256_load_pd(Q.tM), tA = _mm256_load_pd(Q.tA), tB = _mm256_load_pd(Q.tB);
  const __m256d dM = _mm256_load_pd(Q.dM), dA = _mm256_load_pd(Q.dA), dB = _mm256_load_pd(Q.dB);
  const __m256d tf = _mm256_load_pd(Q.tf);
  const __m256i sM = _mm256_load_si256(reinterpret_cast<const __m256i*>(Q.sM));
  const __m256i sA = _mm256_load_si256(reinterpret_cast<const __m256i*>(Q.sA));
  const __m256i sB = _mm256_load_si256(reinterpret_cast<const __m256i*>(Q.sB));
  __m256i idx = _mm256_load_si256(reinterpret_cast<const __m256i*>(Q.idx));
  long(&v)[3][4] = Q.v;
  unsigned stopped = 0, hit = 0;
  for (;;) {
    stopped = static_cast<unsigned>(_mm256_movemask_pd(_mm256_cmp_pd(tM, tf, _CMP_GE_OQ)));
    if (stopped) break;
    const __m256d eA = _mm256_cmp_pd(tA, tM, A > M ? _CMP_LE_OQ : _CMP_LT_OQ);
    const __m256d eB = _mm256_cmp_pd(tB, tM, B > M ? _CMP_LE_OQ : _CMP_LT_OQ);
    const __m256d a_first = _mm256_cmp_pd(tA, tB, _CMP_LT_OQ);  // equal t: B (the higher axis) first
    const __m256d fA = _mm256_andnot_pd(_mm256_andnot_pd(a_first, eB), eA);
    const __m256d fB = _mm256_andnot_pd(fA, eB);
    const __m256i i1 = _mm256_add_epi64(idx, _mm256_add_epi64(_mm256_and_si256(_mm256_castpd_si256(fA), sA),
                                                              _mm256_and_si256(_mm256_castpd_si256(fB), sB)));
    const __m256i i2 = _mm256_add_epi64(idx, _mm256_add_epi64(_mm256_and_si256(_mm256_castpd_si256(eA), sA),
                                                              _mm256_and_si256(_mm256_castpd_si256(eB), sB)));
    const __m256i i3 = _mm256_add_epi64(i2, sM);
    _mm256_store_si256(reinterpret_cast<__m256i*>(v[0]), i1);
    _mm256_store_si256(reinterpret_cast<__m256i*>(v[1]), i2);
    _mm256_store_si256(reinterpret_cast<__m256i*>(v[2]), i3);
    const unsigned h0 = data[v[0][0]] | data[v[1][0]] | data[v[2][0]];
    const unsigned h1 = data[v[0][1]] | data[v[1][1]] | data[v[2][1]];
    const unsigned h2 = data[v[0][2]] | data[v[1][2]] | data[v[2][2]];
    const unsigned h3 = data[v[0][3]] | data[v[1][3]] | data[v[2][3]];
    if ((h0 | h1 | h2 | h3) & mask) {
      hit = ((h0 & mask) ? 1u : 0u) | ((h1 & mask) ? 2u : 0u) | ((h2 & mask) ? 4u : 0u) | ((h3 & mask) ? 8u : 0u);
      break;
    }
    tA = _mm256_add_pd(tA, _mm256_and_pd(eA, dA));
    tB = _mm256_add_pd(tB, _mm256_and_pd(eB, dB));
    tM = _mm256_add_pd(tM, dM);
    idx = i3;
  }
  _mm256_store_pd(Q.tM, tM);
  _mm256_store_pd(Q.tA, tA);
  _mm256_store_pd(Q.tB, tB);
  _mm256_store_si256(reinterpret_cast<__m256i*>(Q.idx), idx);
  *hit_out = hit;
  return stopped;
}
template <>
unsigned runLanes<0, 4>(const Ray& r, Lanes<0, 4>& Q, unsigned* hit) { return runLanes4<0>(r, Q, hit); }
template <>
unsigned runLanes<1, 4>(const Ray& r, Lanes<1, 4>& Q, unsigned* hit) { return runLanes4<1>(r, Q, hit); }
template <>
unsigned runLanes<2, 4>(const Ray& r, Lanes<2, 4>& Q, unsigned* hit) { return runLanes4<2>(r, Q, hit); }
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f")
// The rounds of 8 lanes (all busy) until at least one of them meets a blocking voxel (returned in
// *hit_out, the round's voxels in v) or reaches t_fast (returned). Inlined into its callers, so
// that the lanes' registers stay registers.
template <int M>
__attribute__((always_inline)) inline unsigned rounds8(const std::uint8_t* data, unsigned mask, __m512d& tM, __m512d& tA,
                                                       __m512d& tB, const __m512d& dM, const __m512d& dA, const __m512d& dB,
                                                       const __m512d& tf, const __m512i& sM, const __m512i& sA,
                                                       const __m512i& sB, __m512i& idx, long (&v)[3][8], unsigned* hit_out) {
  constexpr int A = M == 0 ? 1 : 0;
  constexpr int B = M == 2 ? 1 : 2;
  unsigned stopped = 0, hit = 0;
  for (;;) {
    stopped = _mm512_cmp_pd_mask(tM, tf, _CMP_GE_OQ);
    if (stopped) break;
    const __mmask8 eA = _mm512_cmp_pd_mask(tA, tM, A > M ? _CMP_LE_OQ : _CMP_LT_OQ);
    const __mmask8 eB = _mm512_cmp_pd_mask(tB, tM, B > M ? _CMP_LE_OQ : _CMP_LT_OQ);
    const __mmask8 a_first = _mm512_cmp_pd_mask(tA, tB, _CMP_LT_OQ);  // equal t: B first
    const __mmask8 fA = static_cast<__mmask8>(eA & ~(eB & ~a_first));
    const __mmask8 fB = static_cast<__mmask8>(eB & ~fA);
    const __m512i i1 = _mm512_mask_add_epi64(_mm512_mask_add_epi64(idx, fA, idx, sA), fB,
                                             _mm512_mask_add_epi64(idx, fA, idx, sA), sB);
    const __m512i iA = _mm512_mask_add_epi64(idx, eA, idx, sA);
    const __m512i i2 = _mm512_mask_add_epi64(iA, eB, iA, sB);
    const __m512i i3 = _mm512_add_epi64(i2, sM);
    _mm512_store_si512(v[0], i1);
    _mm512_store_si512(v[1], i2);
    _mm512_store_si512(v[2], i3);
    unsigned h[8], any = 0;
    for (int l = 0; l < 8; ++l) any |= h[l] = data[v[0][l]] | data[v[1][l]] | data[v[2][l]];
    if (any & mask) {
      for (int l = 0; l < 8; ++l) hit |= (h[l] & mask) ? 1u << l : 0u;
      break;
    }
    tA = _mm512_mask_add_pd(tA, eA, tA, dA);
    tB = _mm512_mask_add_pd(tB, eB, tB, dB);
    tM = _mm512_add_pd(tM, dM);
    idx = i3;
  }
  *hit_out = hit;
  return stopped;
}

template <int M>
unsigned runLanes8(const Ray& r, Lanes<M, 8>& Q, unsigned* hit_out) {
  __m512d tM = _mm512_load_pd(Q.tM), tA = _mm512_load_pd(Q.tA), tB = _mm512_load_pd(Q.tB);
  const __m512d dM = _mm512_load_pd(Q.dM), dA = _mm512_load_pd(Q.dA), dB = _mm512_load_pd(Q.dB);
  const __m512d tf = _mm512_load_pd(Q.tf);
  const __m512i sM = _mm512_load_si512(Q.sM), sA = _mm512_load_si512(Q.sA), sB = _mm512_load_si512(Q.sB);
  __m512i idx = _mm512_load_si512(Q.idx);
  unsigned hit = 0;
  const unsigned stopped = rounds8<M>(r.g->data, r.mask, tM, tA, tB, dM, dA, dB, tf, sM, sA, sB, idx, Q.v, &hit);
  _mm512_store_pd(Q.tM, tM);
  _mm512_store_pd(Q.tA, tA);
  _mm512_store_pd(Q.tB, tB);
  _mm512_store_si512(Q.idx, idx);
  *hit_out = hit;
  return stopped;
}
template <>
unsigned runLanes<0, 8>(const Ray& r, Lanes<0, 8>& Q, unsigned* hit) { return runLanes8<0>(r, Q, hit); }
template <>
unsigned runLanes<1, 8>(const Ray& r, Lanes<1, 8>& Q, unsigned* hit) { return runLanes8<1>(r, Q, hit); }
template <>
unsigned runLanes<2, 8>(const Ray& r, Lanes<2, 8>& Q, unsigned* hit) { return runLanes8<2>(r, Q, hit); }
#pragma GCC pop_options

// Finishes lane l of lanes of axis M (Lanes or QueuedLanes), which reached t_fast, with the scalar
// code from the lane's state.
template <int M, class LaneState>
void finishLaneOf(const Ray& r, const LaneState& Q, int l, RayHit* out) {
  constexpr int A = M == 0 ? 1 : 0;
  constexpr int B = M == 2 ? 1 : 2;
  Trav s;
  s.t_max[M] = Q.tM[l];
  s.t_max[A] = Q.tA[l];
  s.t_max[B] = Q.tB[l];
  s.t_delta[M] = Q.dM[l];
  s.t_delta[A] = Q.dA[l];
  s.t_delta[B] = Q.dB[l];
  s.sstride[M] = Q.sM[l];
  s.sstride[A] = Q.sA[l];
  s.sstride[B] = Q.sB[l];
  for (int a = 0; a < 3; ++a) s.step[a] = (s.sstride[a] > 0) - (s.sstride[a] < 0);  // strides are positive
  s.t_fast = Q.tf[l];
  s.idx = Q.idx[l];
  r.g->decode(s.idx, s.v);
  out[Q.ray[l]] = traverse(r, s);
}

template <int M, int L>
void lanesFinish(const Ray& r, Lanes<M, L>& Q, int l, RayHit* out) {
  finishLaneOf<M>(r, Q, l, out);
  Q.busy &= ~(1u << l);
}

// Puts a set-up ray into a free lane of its major axis's group; runs the group while all its
// lanes are busy.
template <int M, int L>
void lanesAdd(const Ray& r, Lanes<M, L>& Q, const Trav& s, std::size_t ray, RayHit* out) {
  constexpr int A = M == 0 ? 1 : 0;
  constexpr int B = M == 2 ? 1 : 2;
  constexpr unsigned kAll = (1u << L) - 1;
  const int l = __builtin_ctz(~Q.busy & kAll);
  Q.ray[l] = ray;
  Q.tM[l] = s.t_max[M];
  Q.tA[l] = s.t_max[A];
  Q.tB[l] = s.t_max[B];
  Q.dM[l] = s.t_delta[M];
  Q.dA[l] = s.t_delta[A];
  Q.dB[l] = s.t_delta[B];
  Q.tf[l] = s.t_fast;
  Q.idx[l] = s.idx;
  Q.sM[l] = s.sstride[M];
  Q.sA[l] = s.sstride[A];
  Q.sB[l] = s.sstride[B];
  Q.busy |= 1u << l;
  const Grid& g = *r.g;
  const std::uint8_t* const data = g.data;
  while (Q.busy == kAll) {
    unsigned hit = 0;
    const unsigned stopped = runLanes(r, Q, &hit);
    for (unsigned m = hit; m; m &= m - 1) {
      // The first blocking voxel of the round is the hit (the current voxel is not blocking).
      const int k = __builtin_ctz(m);
      const long h = (data[Q.v[0][k]] & r.mask) ? Q.v[0][k] : (data[Q.v[1][k]] & r.mask) ? Q.v[1][k] : Q.v[2][k];
      long vox[3];
      g.decode(h, vox);
      out[Q.ray[k]] = makeHit(kindOf(data[h]), vox, std::sqrt(g.dist2(vox, r.o)));
    }
    Q.busy &= ~hit;
    for (unsigned m = stopped; m; m &= m - 1) lanesFinish(r, Q, __builtin_ctz(m), out);
  }
}

template <int M, int L>
void lanesDrain(const Ray& r, Lanes<M, L>& Q, RayHit* out) {
  for (unsigned m = Q.busy; m; m &= m - 1) lanesFinish(r, Q, __builtin_ctz(m), out);
}

template <int L>
void castManyLanes(const Ray& r, const std::vector<Eigen::Vector3f>& dirs, RayHit* out) {
  Lanes<0, L> q0;
  Lanes<1, L> q1;
  Lanes<2, L> q2;
  sortIntoLanes(r, dirs, out, q0, q1, q2, [&](auto& q, const Trav& s, std::size_t i) { lanesAdd(r, q, s, i, out); },
                [&](auto& q) { lanesDrain(r, q, out); });
}

// ---- Eight rays at once with a queue (castMany on AVX-512) --------------------------------------
// As the lanes above, with two changes measured on the benchmark's rays: the set-up of the rays is
// done 8 at a time in vector registers (the divisions and the square root of setup(), the same
// IEEE operations, no FMA), and the set-up rays wait in a queue per major axis from which a lane
// freed by a hit is refilled inside the lanes' loop (an expand of the queue's next values into the
// freed lanes), so the lanes' state stays in registers from one ray to the next. Rays that setup()
// would finish at once (no direction), that need the guard, or that start outside the grid take
// the one-ray path (castOne), which gives the same result as the lanes.
constexpr int kQueue = 512;  // rays set up per chunk

struct RayQueue {
  // + 8: a full vector may be read past the last ray
  alignas(64) double tM[kQueue + 8], tA[kQueue + 8], tB[kQueue + 8], dM[kQueue + 8], dA[kQueue + 8], dB[kQueue + 8],
      tf[kQueue + 8];
  alignas(64) long idx[kQueue + 8], sM[kQueue + 8], sA[kQueue + 8], sB[kQueue + 8], ray[kQueue + 8];
  int n = 0;
};

// The lanes of one major axis between chunks.
struct QueuedLanes {
  alignas(64) double tM[8], tA[8], tB[8], dM[8], dA[8], dB[8], tf[8];
  alignas(64) long idx[8], sM[8], sA[8], sB[8], ray[8];
  unsigned busy = 0;
};

#pragma GCC push_options
#pragma GCC target("avx512f")

// Sets up dirs[begin, end) into the queues q[M] (M: the ray's major axis); the rays the lanes do
// not take are cast at once with castOne. Requires the origin inside the grid and not blocking.
void setupChunk8(const Ray& r, const std::vector<Eigen::Vector3f>& dirs, std::size_t begin, std::size_t end,
                 RayQueue* q, RayHit* out) {
  // (The maskz forms of the conversions, the root and the minimum, all lanes on, are the plain
  // ones; GCC 12's plain ones warn of an uninitialized pass-through operand.)
  const Grid& g = *r.g;
  const long o_idx = g.index(r.ov);
  for (std::size_t i0 = begin; i0 < end; i0 += 8) {
    const int cnt = static_cast<int>(std::min<std::size_t>(8, end - i0));
    alignas(32) float fx[8] = {1, 1, 1, 1, 1, 1, 1, 1}, fy[8] = {}, fz[8] = {};
    for (int l = 0; l < cnt; ++l) {
      fx[l] = dirs[i0 + l].x();
      fy[l] = dirs[i0 + l].y();
      fz[l] = dirs[i0 + l].z();
    }
    const __mmask8 valid = static_cast<__mmask8>((1u << cnt) - 1);
    const __m256 x = _mm256_load_ps(fx), y = _mm256_load_ps(fy), z = _mm256_load_ps(fz);
    // octomath::Vector3::normalized() as setup(): float squares summed in float, the root in double.
    const __m256 nsq = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(x, x), _mm256_mul_ps(y, y)), _mm256_mul_ps(z, z));
    const __m512d norm = _mm512_maskz_sqrt_pd(0xFF, _mm512_maskz_cvtps_pd(0xFF, nsq));
    const __mmask8 has_dir = _mm512_cmp_pd_mask(norm, _mm512_setzero_pd(), _CMP_GT_OQ);
    const __m256 fnorm = _mm512_maskz_cvtpd_ps(0xFF, norm);
    const __m512d d[3] = {_mm512_maskz_cvtps_pd(0xFF, _mm256_div_ps(x, fnorm)), _mm512_maskz_cvtps_pd(0xFF, _mm256_div_ps(y, fnorm)),
                          _mm512_maskz_cvtps_pd(0xFF, _mm256_div_ps(z, fnorm))};
    const __m512d big = _mm512_set1_pd(std::numeric_limits<double>::max());
    __m512d t_max[3], t_delta[3];
    __m512i sstride[3];
    __m512d t_exit = big;
    for (int a = 0; a < 3; ++a) {
      const __mmask8 up = _mm512_cmp_pd_mask(d[a], _mm512_setzero_pd(), _CMP_GT_OQ);
      const __mmask8 nz = _mm512_cmp_pd_mask(d[a], _mm512_setzero_pd(), _CMP_NEQ_OQ);
      const __m512d oa = _mm512_set1_pd(static_cast<double>(r.o[a]));
      const __m512d border = _mm512_mask_blend_pd(up, _mm512_set1_pd(r.border[a][0]), _mm512_set1_pd(r.border[a][1]));
      t_max[a] = _mm512_mask_blend_pd(nz, big, _mm512_div_pd(_mm512_sub_pd(border, oa), d[a]));
      t_delta[a] = _mm512_mask_blend_pd(nz, big, _mm512_div_pd(_mm512_set1_pd(g.res), _mm512_abs_pd(d[a])));
      const __m512d far = _mm512_mask_blend_pd(up, _mm512_sub_pd(oa, _mm512_set1_pd(g.lo[a])),
                                               _mm512_sub_pd(_mm512_set1_pd(g.hi[a]), oa));
      const __m512d te = _mm512_mul_pd(_mm512_mul_pd(far, t_delta[a]), _mm512_set1_pd(g.inv_res));
      t_exit = _mm512_mask_blend_pd(nz, t_exit, _mm512_maskz_min_pd(0xFF, te, t_exit));  // std::min(t_exit, te)
      const __m512i st = _mm512_set1_epi64(g.stride[a]);
      sstride[a] = _mm512_mask_blend_epi64(nz, _mm512_setzero_si512(),
                                           _mm512_mask_blend_epi64(up, _mm512_sub_epi64(_mm512_setzero_si512(), st), st));
    }
    // std::min(t_exit - 1e-6 res, t_fast_range)
    const __m512d tf = _mm512_maskz_min_pd(0xFF, _mm512_set1_pd(r.t_fast_range), _mm512_sub_pd(t_exit, _mm512_set1_pd(1e-6 * g.res)));
    // The major axis as sortIntoLanes: (d0 <= d1 && d0 <= d2) ? 0 : d1 <= d2 ? 1 : 2.
    const __mmask8 le01 = _mm512_cmp_pd_mask(t_delta[0], t_delta[1], _CMP_LE_OQ);
    const __mmask8 le02 = _mm512_cmp_pd_mask(t_delta[0], t_delta[2], _CMP_LE_OQ);
    const __mmask8 le12 = _mm512_cmp_pd_mask(t_delta[1], t_delta[2], _CMP_LE_OQ);
    const __mmask8 m0 = le01 & le02;
    const __mmask8 m1 = static_cast<__mmask8>(~m0 & le12);
    const __mmask8 m2 = static_cast<__mmask8>(~m0 & ~le12);
    const __m512d atf = _mm512_abs_pd(tf);
    const __m512d k12 = _mm512_set1_pd(1e-12);
    // needsGuard for each major axis: slack = 1e-12 (|t_fast| + dA + dB), guard when a minor
    // t_delta is within slack of M's.
    const auto guard = [&](int M) {
      const int A = M == 0 ? 1 : 0, B = M == 2 ? 1 : 2;
      const __m512d slack = _mm512_mul_pd(k12, _mm512_add_pd(_mm512_add_pd(atf, t_delta[A]), t_delta[B]));
      return static_cast<__mmask8>(
          _mm512_cmp_pd_mask(_mm512_sub_pd(t_delta[A], t_delta[M]), slack, _CMP_LE_OQ) |
          _mm512_cmp_pd_mask(_mm512_sub_pd(t_delta[B], t_delta[M]), slack, _CMP_LE_OQ));
    };
    const __mmask8 g0 = guard(0), g1 = guard(1), g2 = guard(2);
    const __mmask8 lane_ok = valid & has_dir;
    const __mmask8 take[3] = {static_cast<__mmask8>(lane_ok & m0 & ~g0), static_cast<__mmask8>(lane_ok & m1 & ~g1),
                              static_cast<__mmask8>(lane_ok & m2 & ~g2)};
    const __mmask8 alone = static_cast<__mmask8>(valid & ~(take[0] | take[1] | take[2]));
    for (unsigned m = alone; m; m &= m - 1) {
      const int l = __builtin_ctz(m);
      out[i0 + l] = castOne(r, fx[l], fy[l], fz[l]);
    }
    const __m512i rays = _mm512_add_epi64(_mm512_set1_epi64(static_cast<long>(i0)), _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0));
    const __m512i oidx = _mm512_set1_epi64(o_idx);
    for (int M = 0; M < 3; ++M) {
      const __mmask8 k = take[M];
      if (!k) continue;
      const int A = M == 0 ? 1 : 0, B = M == 2 ? 1 : 2;
      RayQueue& Q = q[M];
      const int n = Q.n;
      _mm512_storeu_pd(Q.tM + n, _mm512_maskz_compress_pd(k, t_max[M]));
      _mm512_storeu_pd(Q.tA + n, _mm512_maskz_compress_pd(k, t_max[A]));
      _mm512_storeu_pd(Q.tB + n, _mm512_maskz_compress_pd(k, t_max[B]));
      _mm512_storeu_pd(Q.dM + n, _mm512_maskz_compress_pd(k, t_delta[M]));
      _mm512_storeu_pd(Q.dA + n, _mm512_maskz_compress_pd(k, t_delta[A]));
      _mm512_storeu_pd(Q.dB + n, _mm512_maskz_compress_pd(k, t_delta[B]));
      _mm512_storeu_pd(Q.tf + n, _mm512_maskz_compress_pd(k, tf));
      _mm512_storeu_si512(Q.idx + n, _mm512_maskz_compress_epi64(k, oidx));
      _mm512_storeu_si512(Q.sM + n, _mm512_maskz_compress_epi64(k, sstride[M]));
      _mm512_storeu_si512(Q.sA + n, _mm512_maskz_compress_epi64(k, sstride[A]));
      _mm512_storeu_si512(Q.sB + n, _mm512_maskz_compress_epi64(k, sstride[B]));
      _mm512_storeu_si512(Q.ray + n, _mm512_maskz_compress_epi64(k, rays));
      Q.n = n + __builtin_popcount(k);
    }
  }
}

template <int M>
void queuedFinish(const Ray& r, const QueuedLanes& Q, int l, RayHit* out) {
  finishLaneOf<M>(r, Q, l, out);
}

// Runs the lanes of axis M over the queue: freed lanes are refilled from it in the loop; returns
// with the lanes' state in L when the queue cannot fill them all.
template <int M>
void runQueue(const Ray& r, QueuedLanes& L, const RayQueue& q, RayHit* out) {
  const Grid& g = *r.g;
  const std::uint8_t* const data = g.data;
  const unsigned mask = r.mask;
  __m512d tM = _mm512_load_pd(L.tM), tA = _mm512_load_pd(L.tA), tB = _mm512_load_pd(L.tB);
  __m512d dM = _mm512_load_pd(L.dM), dA = _mm512_load_pd(L.dA), dB = _mm512_load_pd(L.dB);
  __m512d tf = _mm512_load_pd(L.tf);
  __m512i sM = _mm512_load_si512(L.sM), sA = _mm512_load_si512(L.sA), sB = _mm512_load_si512(L.sB);
  __m512i idx = _mm512_load_si512(L.idx), ray = _mm512_load_si512(L.ray);
  unsigned busy = L.busy;
  int pos = 0;
  alignas(64) long v[3][8];
  alignas(64) long rays[8];
  // The lanes' state back into L (for the scalar finish of a lane, and between chunks).
  const auto save = [&] {
    _mm512_store_pd(L.tM, tM);
    _mm512_store_pd(L.tA, tA);
    _mm512_store_pd(L.tB, tB);
    _mm512_store_pd(L.dM, dM);
    _mm512_store_pd(L.dA, dA);
    _mm512_store_pd(L.dB, dB);
    _mm512_store_pd(L.tf, tf);
    _mm512_store_si512(L.idx, idx);
    _mm512_store_si512(L.sM, sM);
    _mm512_store_si512(L.sA, sA);
    _mm512_store_si512(L.sB, sB);
    _mm512_store_si512(L.ray, ray);
  };
  for (;;) {
    // Refill the free lanes from the queue (the lowest free lanes first).
    unsigned free = ~busy & 0xFFu;
    if (free) {
      const int avail = q.n - pos;
      if (avail <= 0) break;
      unsigned k = free;
      for (int c = __builtin_popcount(free); c > avail; --c) k &= ~(1u << (31 - __builtin_clz(k)));  // drop the highest
      const __mmask8 m = static_cast<__mmask8>(k);
      tM = _mm512_mask_expand_pd(tM, m, _mm512_loadu_pd(q.tM + pos));
      tA = _mm512_mask_expand_pd(tA, m, _mm512_loadu_pd(q.tA + pos));
      tB = _mm512_mask_expand_pd(tB, m, _mm512_loadu_pd(q.tB + pos));
      dM = _mm512_mask_expand_pd(dM, m, _mm512_loadu_pd(q.dM + pos));
      dA = _mm512_mask_expand_pd(dA, m, _mm512_loadu_pd(q.dA + pos));
      dB = _mm512_mask_expand_pd(dB, m, _mm512_loadu_pd(q.dB + pos));
      tf = _mm512_mask_expand_pd(tf, m, _mm512_loadu_pd(q.tf + pos));
      idx = _mm512_mask_expand_epi64(idx, m, _mm512_loadu_si512(q.idx + pos));
      sM = _mm512_mask_expand_epi64(sM, m, _mm512_loadu_si512(q.sM + pos));
      sA = _mm512_mask_expand_epi64(sA, m, _mm512_loadu_si512(q.sA + pos));
      sB = _mm512_mask_expand_epi64(sB, m, _mm512_loadu_si512(q.sB + pos));
      ray = _mm512_mask_expand_epi64(ray, m, _mm512_loadu_si512(q.ray + pos));
      pos += __builtin_popcount(k);
      busy |= k;
      if (busy != 0xFFu) break;  // the queue is empty; the lanes wait for the next chunk
    }
    // The rounds until a lane hits or reaches t_fast.
    unsigned hit = 0;
    const unsigned stopped = rounds8<M>(data, mask, tM, tA, tB, dM, dA, dB, tf, sM, sA, sB, idx, v, &hit);
    _mm512_store_si512(rays, ray);
    for (unsigned m = hit; m; m &= m - 1) {
      // The first blocking voxel of the round is the hit (the current voxel is not blocking).
      const int k = __builtin_ctz(m);
      const long hv = (data[v[0][k]] & mask) ? v[0][k] : (data[v[1][k]] & mask) ? v[1][k] : v[2][k];
      long vox[3];
      g.decode(hv, vox);
      out[rays[k]] = makeHit(kindOf(data[hv]), vox, std::sqrt(g.dist2(vox, r.o)));
    }
    busy &= ~hit;
    if (stopped) {
      save();
      for (unsigned m = stopped; m; m &= m - 1) queuedFinish<M>(r, L, __builtin_ctz(m), out);
      busy &= ~stopped;
    }
  }
  save();
  L.busy = busy;
}
#pragma GCC pop_options

void castManyQueued8(const Ray& r, const std::vector<Eigen::Vector3f>& dirs, RayHit* out) {
  RayQueue q[3];
  QueuedLanes lanes[3];
  for (std::size_t b = 0; b < dirs.size(); b += kQueue) {
    for (auto& x : q) x.n = 0;
    setupChunk8(r, dirs, b, std::min(dirs.size(), b + kQueue), q, out);
    runQueue<0>(r, lanes[0], q[0], out);
    runQueue<1>(r, lanes[1], q[1], out);
    runQueue<2>(r, lanes[2], q[2], out);
  }
  for (unsigned m = lanes[0].busy; m; m &= m - 1) queuedFinish<0>(r, lanes[0], __builtin_ctz(m), out);
  for (unsigned m = lanes[1].busy; m; m &= m - 1) queuedFinish<1>(r, lanes[1], __builtin_ctz(m), out);
  for (unsigned m = lanes[2].busy; m; m &= m - 1) queuedFinish<2>(r, lanes[2], __builtin_ctz(m), out);
}

// The widest lanes this CPU runs (8: AVX-512F, 4: AVX2, else 2).
int cpuLanes() {
  static const int lanes = __builtin_cpu_supports("avx512f") ? 8 : __builtin_cpu_supports("avx2") ? 4 : 2;
  return lanes;
}
#endif

}  // namespace

struct DenseRayFan::Impl {
  Grid g;
  Ray r;
  Impl(const StateGrid& grid, const Eigen::Vector3d& origin) : g(grid), r(g, origin, CastQuery{}) {}
};

DenseRayFan::DenseRayFan(const StateGrid& grid, const Eigen::Vector3d& origin)
    : impl_(std::make_unique<Impl>(grid, origin)) {}
DenseRayFan::~DenseRayFan() = default;

RayHit DenseRayFan::cast(const Eigen::Vector3d& direction, double max_range_m) const {
  // The range fields of Ray as its constructor sets them for a query with this max range.
  Ray r = impl_->r;
  r.limited = max_range_m > 0.0;
  r.max_r2 = max_range_m * max_range_m;
  r.t_fast_range = r.limited ? max_range_m - impl_->g.res * kSqrt3 : std::numeric_limits<double>::infinity();
  return castOne(r, static_cast<float>(direction.x()), static_cast<float>(direction.y()),
                 static_cast<float>(direction.z()));
}

DenseRayCaster::DenseRayCaster(const StateGrid& grid) : grid_(grid) {}

RayHit DenseRayCaster::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                            const CastQuery& query) const {
  const Grid g(grid_);
  const Ray r(g, origin, query);
  return castOne(r, static_cast<float>(direction.x()), static_cast<float>(direction.y()),
                 static_cast<float>(direction.z()));
}

void DenseRayCaster::castMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                              const CastQuery& query, std::vector<RayHit>& out) const {
  out.resize(directions.size());
  const Grid g(grid_);
  const Ray r(g, origin, query);
#if defined(ESS_RAYCAST_WIDE)
  const int lanes = std::min(cpuLanes(), g_max_lanes.load(std::memory_order_relaxed));
  if (lanes == 8) {
    if (r.o_inside && !(r.o_state & r.mask)) return castManyQueued8(r, directions, out.data());
    return castManyLanes<8>(r, directions, out.data());
  }
  if (lanes == 4) return castManyLanes<4>(r, directions, out.data());
#endif
#if defined(__SSE2__) && !defined(ESS_RAYCAST_SCALAR)
  if (g_max_lanes.load(std::memory_order_relaxed) < 2) {
    for (std::size_t i = 0; i < directions.size(); ++i)
      out[i] = castOne(r, directions[i].x(), directions[i].y(), directions[i].z());
    return;
  }
  castManyPaired(r, directions, out.data());
#else
  for (std::size_t i = 0; i < directions.size(); ++i)
    out[i] = castOne(r, directions[i].x(), directions[i].y(), directions[i].z());
#endif
}

// ---- SkipRayCaster: DenseRayCaster's walk with jumps over the distance field ------------------

namespace {

constexpr unsigned kJumpMin = 6;  // jump where the distance is at least this (a jump costs ~3 steps)
constexpr double kWalk = 12.0;    // voxel edges walked (fast phase) between looks at the field

// The walk of traverse() with jumps. `s` is set up by setup(); the current voxel s.v is tested
// (not blocking). Where dist[current] = D >= kJumpMin and the landing time is below t_fast, the ray
// moves to the voxel holding the point (D - 1) voxel edges past where it leaves the current voxel,
// with tMax recomputed there as castRay's setup does; otherwise one castRay step. Past t_fast,
// slowLoop() finishes the ray exactly.
RayHit traverseSkip(const Ray& r, Trav& s, const std::uint8_t* dist) {
  const Grid& g = *r.g;
  long* v = s.v;
  double* t = s.t_max;
  const double* dl = s.t_delta;
  const double t_fast = s.t_fast;
  const double res = g.res;
  double inv_d[3];  // 1 / direction (0 for an axis without steps)
  for (int a = 0; a < 3; ++a) inv_d[a] = s.step[a] ? s.step[a] * dl[a] * g.inv_res : 0.0;
  const double half = 0.5 * res;
  long idx = s.idx;
  for (;;) {
    const unsigned D = dist[idx];
    if (D >= kJumpMin) {
      const double te = std::min(t[0], std::min(t[1], t[2]));
      const double tj = te + static_cast<double>(D - 1) * res;
      if (tj < t_fast) {
        for (int a = 0; a < 3; ++a) {
          if (!s.step[a]) continue;
          const double p = r.o[a] + tj * (s.step[a] * res / dl[a]);
          // The landing voxel, kept within D - 1 of the current one against rounding.
          long nv = g.voxelOf(p, a);
          nv = std::clamp(nv, v[a] - static_cast<long>(D - 1), v[a] + static_cast<long>(D - 1));
          v[a] = nv;
          t[a] = (g.center(nv, a) + s.step[a] * half - r.o[a]) * inv_d[a];
        }
        idx = g.index(v);
        continue;  // within the free cube around the previous voxel: not blocking
      }
    }
    // Walk with the fast phase for a window of kWalk voxel edges, then look at the field again.
    const double te = std::min(t[0], std::min(t[1], t[2]));
    const double w_end = te + kWalk * res;
    s.idx = idx;
    s.t_fast = std::min(t_fast, w_end);
    RayHit out;
    if (fastPhase(r, s, out)) return out;
    if (w_end >= t_fast) {
      s.t_fast = t_fast;
      return slowLoop(r, s);
    }
    idx = s.idx;
  }
}

// Chessboard distance transform (two passes over the 26-neighbourhood, exact for this metric):
// 0 where (state & mask), else the distance in voxels to the nearest such voxel, capped at 255.
void chessboard(const StateGrid& grid, std::uint8_t mask, std::vector<std::uint8_t>& out) {
  const auto& ge = grid.geometry();
  const long nx = ge.size[0], ny = ge.size[1], nz = ge.size[2];
  const auto& d = grid.data();
  out.resize(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) out[i] = (d[i] & mask) ? 0 : 255;
  if (d.empty()) return;
  std::uint8_t* D = out.data();
  const long sy = nx, sz = nx * ny;
  auto sat = [](unsigned v) { return static_cast<std::uint8_t>(v >= 254 ? 255 : v + 1); };
  // One pass: `dir` +1 forward (neighbours at lower indices), -1 backward.
  auto pass = [&](int dir) {
    for (long zi = 0; zi < nz; ++zi) {
      const long z = dir > 0 ? zi : nz - 1 - zi;
      for (long yi = 0; yi < ny; ++yi) {
        const long y = dir > 0 ? yi : ny - 1 - yi;
        std::uint8_t* row = D + z * sz + y * sy;
        // The 9 neighbours in the previous plane and the 3 in the previous row (x - 1, x, x + 1).
        const std::uint8_t* prev[4] = {nullptr, nullptr, nullptr, nullptr};
        int np = 0;
        const long pz = z - dir, py = y - dir;
        if (pz >= 0 && pz < nz) {
          for (long dy = -1; dy <= 1; ++dy)
            if (y + dy >= 0 && y + dy < ny) {
              if (np < 3) prev[np++] = D + pz * sz + (y + dy) * sy;
            }
        }
        const std::uint8_t* prow = (py >= 0 && py < ny) ? D + z * sz + py * sy : nullptr;
        for (long x = 0; x < nx; ++x) {
          unsigned m = 255;
          for (int k = 0; k < np; ++k) {
            const std::uint8_t* q = prev[k];
            m = std::min<unsigned>(m, q[x]);
            if (x > 0) m = std::min<unsigned>(m, q[x - 1]);
            if (x + 1 < nx) m = std::min<unsigned>(m, q[x + 1]);
          }
          if (prow) {
            m = std::min<unsigned>(m, prow[x]);
            if (x > 0) m = std::min<unsigned>(m, prow[x - 1]);
            if (x + 1 < nx) m = std::min<unsigned>(m, prow[x + 1]);
          }
          if (m < 255 && sat(m) < row[x]) row[x] = sat(m);
        }
        // Along the row: the x - dir neighbour (sequential).
        if (dir > 0) {
          for (long x = 1; x < nx; ++x)
            if (sat(row[x - 1]) < row[x]) row[x] = sat(row[x - 1]);
        } else {
          for (long x = nx - 2; x >= 0; --x)
            if (sat(row[x + 1]) < row[x]) row[x] = sat(row[x + 1]);
        }
      }
    }
  };
  pass(+1);
  pass(-1);
}

}  // namespace

SkipRayCaster::SkipRayCaster(const StateGrid& grid) : grid_(grid) { refresh(); }

void SkipRayCaster::refresh() {
  chessboard(grid_, kOccupiedBit, dist_);
  has_unknown_ = grid_.count(VoxelState::Unknown) > 0;
  if (has_unknown_) chessboard(grid_, kOccupiedBit | kUnknownBit, dist_unknown_);
  else dist_unknown_.clear();
}

RayHit SkipRayCaster::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                           const CastQuery& query) const {
  const Grid g(grid_);
  const Ray r(g, origin, query);
  Trav s;
  RayHit out;
  if (!setup(r, static_cast<float>(direction.x()), static_cast<float>(direction.y()),
             static_cast<float>(direction.z()), s, out))
    return out;
  return traverseSkip(r, s, distances(query.stop_at_unknown).data());
}

void SkipRayCaster::castMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                             const CastQuery& query, std::vector<RayHit>& out) const {
  out.resize(directions.size());
  const Grid g(grid_);
  const Ray r(g, origin, query);
  const std::uint8_t* dist = distances(query.stop_at_unknown).data();
  for (std::size_t i = 0; i < directions.size(); ++i) {
    Trav s;
    if (!setup(r, directions[i].x(), directions[i].y(), directions[i].z(), s, out[i])) continue;
    out[i] = traverseSkip(r, s, dist);
  }
}

}  // namespace ess::raycast
