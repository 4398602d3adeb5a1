#pragma once
// The dynamic model of the NBS phase (thesis Sec. 3.4.3, "Dynamic model update"): every LiDAR scan
// is integrated into a dense StateGrid (free / occupied / unknown), with the operator filter and
// the dynamic-object eraser. OctoMap stays the exchange format (exportOctree()); the dense grid is
// what makes integration at the sensor's rate possible (OctoMap's insertPointCloud takes seconds
// per OS0-128 scan).

#include "ess/raycast/state_grid.hpp"
#include "ess/world/voxel_grid.hpp"

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace ess::nbs {

/// Visits, in order, every voxel of the grid `g` that the segment a -> b passes through (an
/// Amanatides-Woo walk from a's voxel to b's voxel; on an exact tie the higher axis steps first, as
/// OctoMap's castRay). `visit(linear_index)` is called once per voxel (index as
/// GridGeometry::index). The segment is clipped to the grid box: a start outside the grid starts
/// at the entry voxel, an end outside ends at the exit voxel. The voxel holding b (b inside the
/// grid) is visited only when `include_end`. The walk takes exactly |b_voxel - a_voxel|_1 steps
/// (per-axis step counts are exhausted, never overshot), so it ends in b's voxel and never leaves
/// the box spanned by the two voxels. Returns the number of voxels visited.
template <class Visit>
std::size_t forEachVoxelOnSegment(const world::GridGeometry& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  bool include_end, Visit&& visit);

/// The blocks of kEdge^3 voxels of a grid (block (i, j, k) holds voxels [8i, 8i + 8) x ...; x
/// fastest in `marked`) that hold a voxel a walk must visit: forEachVoxelOnSegmentIn skips the
/// others.
struct BlockMask {
  static constexpr long kEdge = 8;
  long blocks[3] = {0, 0, 0};         ///< ceil(grid size / kEdge) per axis
  std::vector<std::uint8_t> marked;   ///< 1: marked; blocks[0] * blocks[1] * blocks[2] bytes
  /// Per block, the chessboard distance (in blocks, at most 255) to the nearest marked block
  /// (setDistances()); empty: none, the walk then follows every block.
  std::vector<std::uint8_t> distance;
  /// Following the blocks costs about as much per block as walking its voxels does per voxel, so
  /// a skipping walk pays only where most blocks are settled: on the Sec. 4.2.3 mission 5-30 % of
  /// the dynamic model's blocks are marked after its first 50 scans (its integration 48 s -> 31 s),
  /// on the 10 scans of lidar_integrate into a fresh model 83-100 % (there it was 1.5x slower).
  /// The models use it while fewer than this fraction of the blocks are marked.
  static constexpr double kSkipBelowMarkedFraction = 0.5;
  /// Fills `distance` from `marked` (two raster passes over the 26 neighbours, exact for the
  /// chessboard distance).
  void setDistances();
  /// Whether a walk skipping the unmarked blocks pays (fewer than kSkipBelowMarkedFraction of
  /// the blocks marked); if so, also fills `distance` (setDistances()).
  bool prepareSkipping();
  /// Sizes the mask for `g` and marks the blocks holding a voxel that `hit` picks. hit(offset, n)
  /// gets the grid index of n <= 8 voxels of one block's row (8 but at the grid's x end) and
  /// returns nonzero when one of them is picked; loadVoxels reads them as one word (padded with
  /// Free bytes, which the models' predicates never pick).
  template <class Hit>
  void markWhere(const world::GridGeometry& g, Hit&& hit);
  /// The n <= 8 state bytes at p as a little-endian word, zero (Free) beyond n.
  static std::uint64_t loadVoxels(const std::uint8_t* p, long n) {
    std::uint64_t w = 0;
    if (n == kEdge) std::memcpy(&w, p, sizeof w);
    else
      for (long i = 0; i < n; ++i) w |= static_cast<std::uint64_t>(p[i]) << (8 * i);
    return w;
  }
};

template <class Hit>
void BlockMask::markWhere(const world::GridGeometry& g, Hit&& hit) {
  static_assert(kEdge == 8, "one 64-bit word per block row");
  const long nx = g.size[0], ny = g.size[1], nz = g.size[2];
  for (int a = 0; a < 3; ++a) blocks[a] = (g.size[a] + kEdge - 1) / kEdge;
  marked.assign(static_cast<std::size_t>(blocks[0] * blocks[1] * blocks[2]), 0);
  for (long z = 0; z < nz; ++z)
    for (long y = 0; y < ny; ++y) {
      const std::size_t row = static_cast<std::size_t>((z * ny + y) * nx);
      std::uint8_t* out = marked.data() + ((z / kEdge) * blocks[1] + y / kEdge) * blocks[0];
      const long words = nx / kEdge;  // whole block rows (n a constant, loadVoxels one load)
      for (long k = 0; k < words; ++k)
        out[k] |= static_cast<std::uint8_t>(hit(row + static_cast<std::size_t>(k * kEdge), kEdge) != 0);
      if (words * kEdge < nx)
        out[words] |= static_cast<std::uint8_t>(hit(row + static_cast<std::size_t>(words * kEdge), nx - words * kEdge) != 0);
    }
}

/// forEachVoxelOnSegment's walk without the voxels of the blocks not marked in `mask` (built for
/// g's size): the voxels it visits are those forEachVoxelOnSegment visits in marked blocks, in
/// the same order, possibly with some in unmarked blocks; it returns the same count (the voxels
/// of the whole walk). So a visit that changes nothing in unmarked blocks gives exactly
/// forEachVoxelOnSegment's result. The blocks are followed with approximate crossing parameters
/// (within ~1e-13 of the walk's own running sums); where two crossings are within 1e-9 of each
/// other it does not skip there, and where the walk's state after the skipped voxels would not be
/// unambiguous it walks on voxel by voxel. The state it resumes from is the walk's own
/// (detail::advanceSum). With mask.distance set it jumps over whole cubes of unmarked blocks.
template <class Visit>
std::size_t forEachVoxelOnSegmentIn(const world::GridGeometry& g, const BlockMask& mask, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, bool include_end, Visit&& visit);

namespace detail {
/// Sorts (key, index) pairs whose indices increase along `v` (as pass 1 pushes them) into
/// std::sort's order, by a stable radix sort over the key bytes that vary (8 bits a pass);
/// `scratch` is a buffer it reuses. On 94 k pairs like a LiDAR scan's rays that end outside the
/// grid or beyond range: 1.0 ms against 5.9 ms for std::sort.
void sortKeyedByIncreasingIndex(std::vector<std::pair<std::uint64_t, std::uint32_t>>& v,
                                std::vector<std::pair<std::uint64_t, std::uint32_t>>& scratch);

/// The result of `n` additions t = t + delta in double, each rounded to nearest (what a walk's
/// running sum gives after n steps), in O(binades) instead of O(n): within a binade of width
/// 2^e, t + delta rounds to t + r with r = delta rounded to the binade's ulp, unless delta is
/// exactly half-way between two multiples of it (then the sum is done step by step). Fewer than
/// kPlainSteps steps are summed one by one: that is faster below a few hundred steps (a binade
/// costs a division and a few dependent operations; measured: 24 against 107 ns at 64 steps, 104
/// against 150 ns at 256, 517 against 195 ns at 1024).
inline double advanceSum(double t, double delta, long n) {
  constexpr std::uint64_t kExp = 0x7FF0000000000000ULL, kOne = 1ULL << 52;
  constexpr long kPlainSteps = 256;
  if (n < kPlainSteps) {
    for (; n > 0; --n) t += delta;
    return t;
  }
  while (n > 0) {
    const double t1 = t + delta;
    std::uint64_t bits;
    std::memcpy(&bits, &t, sizeof bits);
    const std::uint64_t e = bits & kExp;
    if (n < 3 || !(t > 0.0) || !(delta > 0.0) || e <= 53 * kOne || e >= kExp - kOne) {
      t = t1;
      --n;
      continue;
    }
    double top, u;  // the next binade's start and this binade's ulp
    const std::uint64_t top_bits = e + kOne, u_bits = e - 52 * kOne;
    std::memcpy(&top, &top_bits, sizeof top);
    std::memcpy(&u, &u_bits, sizeof u);
    if (!(t1 < top)) {  // this step leaves the binade
      t = t1;
      --n;
      continue;
    }
    const double r = t1 - t;  // exact: both in this binade
    if (r == 0.0) return t;   // delta below half an ulp: the sum never moves
    if (delta - r == 0.5 * u || r - delta == 0.5 * u) {  // a tie: rounds to even, step by step
      t = t1;
      --n;
      continue;
    }
    // The steps that stay in the binade: t + k r <= top - u (all exact multiples of u).
    const double last = top - u;
    double k = std::floor((last - t) / r);
    while (k > 0 && t + k * r > last) k -= 1;
    while (t + (k + 1) * r <= last) k += 1;
    const long steps = static_cast<long>(std::min(k, static_cast<double>(n)));
    if (steps < 1) {
      t = t1;
      --n;
      continue;
    }
    t = t + static_cast<double>(steps) * r;
    n -= steps;
  }
  return t;
}
}  // namespace detail

struct IntegrateOptions {
  /// Points farther than this from the sensor are integrated as free space up to this range
  /// only (the voxel holding the truncated end is not freed, as OctoMap's insertPointCloud).
  double max_range_m = 50.0;
  /// Points nearer than this (and points at the sensor origin) are dropped.
  double min_range_m = 0.0;
  /// Operator filter (Sec. 3.4.3): drop points in the rear circular sector of central angle
  /// operator_sector_deg (symmetric about the rear axis, boundary included) that are closer than
  /// operator_range_m to the sensor in x-y. The heading is the sensor pose's +x axis projected to
  /// x-y (no filtering when that projection vanishes); points straight above or below the sensor
  /// (zero x-y distance) are kept.
  bool operator_filter = true;
  double operator_sector_deg = 60.0;
  double operator_range_m = 2.0;
  /// The dynamic-object eraser runs on every eraser_period-th scan (the 10th, 20th, ... scan
  /// integrated by this model); 0 or less: never.
  int eraser_period = 10;
  /// true: one ray per distinct endpoint voxel (the first point of the scan in that voxel), and one
  /// per distinct truncated-end voxel; false: one ray per point (exact, slower).
  bool dedup_endpoints = true;
  /// true: the rays skip the 8^3 blocks where carving changes nothing (no unknown voxel; on
  /// eraser scans no unknown or occupied one): the same model and stats, faster once most of the
  /// hall is seen (used on scans where fewer than half the blocks need a walk). false: every
  /// voxel of every ray is walked (the reference).
  bool skip_settled_blocks = true;
};

/// What one integrateScan() did.
struct IntegrateStats {
  std::size_t scan_index = 0;           ///< 1-based number of this scan in the model
  bool eraser_ran = false;
  std::size_t points_in = 0;            ///< points given
  std::size_t points_used = 0;          ///< endpoints integrated (within range, not filtered)
  std::size_t points_operator = 0;      ///< dropped by the operator filter
  std::size_t points_min_range = 0;     ///< dropped: nearer than min_range_m (or at the origin)
  std::size_t points_invalid = 0;       ///< dropped: not finite
  std::size_t points_max_range = 0;     ///< beyond max_range_m: free space only
  std::size_t points_outside_grid = 0;  ///< endpoints (counted in points_used) outside the grid
  std::size_t endpoint_voxels = 0;      ///< distinct endpoint voxels inside the grid
  std::size_t rays_cast = 0;            ///< rays carved (after dedup)
  std::size_t voxel_steps = 0;          ///< voxels visited by the carved rays
  std::size_t voxels_occupied = 0;      ///< voxels that became Occupied (were Free or Unknown)
  std::size_t voxels_freed = 0;         ///< voxels that became Free from Unknown
  std::size_t voxels_erased = 0;        ///< Occupied voxels set Free by the eraser
};

/// The LiDAR map of the NBS phase over a fixed grid, all Unknown at the start.
///
/// integrateScan(): endpoint voxels become Occupied; the voxels along each ray from the sensor
/// origin to its endpoint (the endpoint's voxel excluded) become Free unless Occupied: a ray
/// never frees an occupied voxel, except on eraser scans, where every Occupied voxel strictly
/// before an endpoint along its ray (not itself an endpoint voxel of this scan) is set Free: model
/// points in front of currently gathered points cannot exist (Sec. 3.4.3). The eraser acts on rays
/// to endpoints only, not on rays truncated at max range. The result does not depend on the order
/// of the points, except for which point represents a voxel under dedup_endpoints.
class DynamicModel {
 public:
  explicit DynamicModel(const world::GridGeometry& geometry);

  /// `points_world` are in the world frame; the sensor origin is sensor_pose_world's translation.
  IntegrateStats integrateScan(const Eigen::Isometry3d& sensor_pose_world,
                               const std::vector<Eigen::Vector3f>& points_world,
                               const IntegrateOptions& options = {});

  const raycast::StateGrid& grid() const { return grid_; }
  raycast::StateGrid& grid() { return grid_; }
  const world::GridGeometry& geometry() const { return grid_.geometry(); }
  /// Scans integrated so far (the eraser counter).
  std::size_t scanCount() const { return scans_; }
  /// Sets the model to a saved one: `states` (VoxelState values, as grid().data()) and the scans
  /// integrated (the eraser counter). std::invalid_argument when the size is not the grid's or a
  /// value is not a state; the model is then unchanged.
  void restore(std::vector<std::uint8_t> states, std::size_t scan_count);
  /// The model as an OctoMap tree (occupied and free voxels; unknown ones absent).
  std::unique_ptr<octomap::OcTree> exportOctree() const;

 private:
  raycast::StateGrid grid_;
  std::size_t scans_ = 0;
  // Per-scan scratch, kept to avoid reallocations.
  std::vector<std::uint32_t> reps_;                           // point index of each ray to carve
  std::vector<std::pair<std::uint64_t, std::uint32_t>> far_;  // (end-voxel key, point) of the other rays
  std::vector<std::pair<std::uint64_t, std::uint32_t>> far_scratch_;  // the sort's buffer
  std::vector<std::uint64_t> rep_voxels_;                     // endpoint voxels marked this scan
  BlockMask mask_;                                            // the blocks pass 2 may change
};

// ---------------------------------------------------------------------------------------------
// Implementation of forEachVoxelOnSegment and forEachVoxelOnSegmentIn.

namespace detail {

/// The walk of one segment, set up: the start voxel, the steps per axis and the crossing
/// parameters of Amanatides-Woo (t along the segment, 0 at a and 1 at b).
struct SegmentWalk {
  long idx = 0;       ///< the start voxel's linear index
  long sv[3] = {};    ///< the start voxel
  int step[3] = {};   ///< +1, -1 or 0 per axis
  long rem[3] = {};   ///< steps along each axis
  long sstride[3] = {};
  double t_max[3] = {}, t_delta[3] = {};  ///< the first crossing per axis (inf: none) and the spacing
  long take = 0;      ///< steps taken (the last one, into b's voxel, only when include_end)
};

/// Sets `w` up for the segment a -> b; false when the walk visits nothing.
inline bool setupSegmentWalk(const world::GridGeometry& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             bool include_end, SegmentWalk& w) {
  const double inf = std::numeric_limits<double>::infinity();
  double pa[3], pb[3], d[3];
  long n[3];
  for (int ax = 0; ax < 3; ++ax) {
    // The same expression as GridGeometry::voxelOf, so that a's and b's voxels agree with it.
    pa[ax] = (a[ax] - g.origin[ax]) / g.resolution;
    pb[ax] = (b[ax] - g.origin[ax]) / g.resolution;
    d[ax] = pb[ax] - pa[ax];
    n[ax] = g.size[ax];
    if (n[ax] <= 0) return false;
  }
  // Clip the segment (parameter t in [0, 1]) to the grid box [0, n) in voxel units.
  double t0 = 0.0, t1 = 1.0;
  for (int ax = 0; ax < 3; ++ax) {
    if (d[ax] == 0.0) {
      if (!(pa[ax] >= 0.0 && pa[ax] < static_cast<double>(n[ax]))) return false;
      continue;
    }
    double ta = (0.0 - pa[ax]) / d[ax], tb = (static_cast<double>(n[ax]) - pa[ax]) / d[ax];
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) t0 = ta;
    if (tb < t1) t1 = tb;
  }
  if (!(t0 <= t1)) return false;  // misses the box (or NaN)
  const bool end_inside = t1 >= 1.0;
  long ev[3];
  for (int ax = 0; ax < 3; ++ax) {
    const double s = t0 > 0.0 ? pa[ax] + t0 * d[ax] : pa[ax];
    const double e = end_inside ? pb[ax] : pa[ax] + t1 * d[ax];
    w.sv[ax] = std::clamp(static_cast<long>(std::floor(s)), 0L, n[ax] - 1);
    ev[ax] = std::clamp(static_cast<long>(std::floor(e)), 0L, n[ax] - 1);
  }
  if (!end_inside) include_end = true;  // the exit voxel is not b's voxel
  const long stride[3] = {1, n[0], n[0] * n[1]};
  long steps = 0;
  for (int ax = 0; ax < 3; ++ax) {
    const int step = d[ax] > 0.0 ? 1 : (d[ax] < 0.0 ? -1 : 0);
    w.step[ax] = step;
    w.rem[ax] = step == 0 ? 0 : std::max(0L, (ev[ax] - w.sv[ax]) * step);
    w.sstride[ax] = step * stride[ax];
    if (w.rem[ax] > 0) {
      w.t_max[ax] = (static_cast<double>(w.sv[ax] + (step > 0 ? 1 : 0)) - pa[ax]) / d[ax];
      w.t_delta[ax] = 1.0 / std::fabs(d[ax]);
    } else {
      w.t_max[ax] = inf;
      w.t_delta[ax] = 0.0;
    }
    steps += w.rem[ax];
  }
  w.idx = w.sv[0] + w.sv[1] * stride[1] + w.sv[2] * stride[2];
  // Voxels visited: the start voxel, then one per step; the last step (into b's voxel) is not
  // taken unless include_end.
  w.take = include_end ? steps : steps - 1;
  return w.take >= 0;
}

/// Where a walk is: the voxel, the next crossing per axis (inf: none left) and the steps left.
struct WalkState {
  long idx;
  double t[3];
  long r[3];
};

/// `count` steps of the walk from `s` (updated), visiting the voxel after each step.
template <class Visit>
inline void walkSteps(WalkState& s, const SegmentWalk& w, long count, Visit& visit) {
  const double inf = std::numeric_limits<double>::infinity();
  long idx = s.idx, rx = s.r[0], ry = s.r[1], rz = s.r[2];
  double tx = s.t[0], ty = s.t[1], tz = s.t[2];
  for (long i = 0; i < count; ++i) {
    if (tx < ty) {
      if (tx < tz) {
        idx += w.sstride[0];
        tx = --rx > 0 ? tx + w.t_delta[0] : inf;
      } else {
        idx += w.sstride[2];
        tz = --rz > 0 ? tz + w.t_delta[2] : inf;
      }
    } else if (ty < tz) {
      idx += w.sstride[1];
      ty = --ry > 0 ? ty + w.t_delta[1] : inf;
    } else {
      idx += w.sstride[2];
      tz = --rz > 0 ? tz + w.t_delta[2] : inf;
    }
    visit(static_cast<std::size_t>(idx));
  }
  s = {idx, {tx, ty, tz}, {rx, ry, rz}};
}

}  // namespace detail

template <class Visit>
std::size_t forEachVoxelOnSegment(const world::GridGeometry& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  bool include_end, Visit&& visit) {
  detail::SegmentWalk w;
  if (!detail::setupSegmentWalk(g, a, b, include_end, w)) return 0;
  visit(static_cast<std::size_t>(w.idx));
  detail::WalkState s{w.idx, {w.t_max[0], w.t_max[1], w.t_max[2]}, {w.rem[0], w.rem[1], w.rem[2]}};
  detail::walkSteps(s, w, w.take, visit);
  return static_cast<std::size_t>(w.take + 1);
}

// The skipping walk follows the block crossings in the order of their approximate parameters
// (running sums of B t_delta from t_max + jn t_delta: within ~1e-10 of the walk's running sums
// even for the 2^20 steps of an axis, ~1e-14 for a factory's; kTie is far above that). Runs of
// marked blocks are walked voxel by voxel from the walk's exact state; between runs the state is
// moved on by the crossings below a cut, a parameter with no approximate crossing within kTie of
// it (so the approximate and the exact counts agree), their exact sums given by
// detail::advanceSum. Where a crossing is within kTie of a block crossing the walk goes on voxel
// by voxel.
template <class Visit>
std::size_t forEachVoxelOnSegmentIn(const world::GridGeometry& g, const BlockMask& mask, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, bool include_end, Visit&& visit) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr double kTie = 1e-9;
  constexpr long B = BlockMask::kEdge;
  constexpr long kLongRun = 3;
  detail::SegmentWalk w;
  if (!detail::setupSegmentWalk(g, a, b, include_end, w)) return 0;
  const long bstride[3] = {1, mask.blocks[0], mask.blocks[0] * mask.blocks[1]};
  long bidx = 0;
  for (int ax = 0; ax < 3; ++ax) bidx += (w.sv[ax] / B) * bstride[ax];
  detail::WalkState s{w.idx, {w.t_max[0], w.t_max[1], w.t_max[2]}, {w.rem[0], w.rem[1], w.rem[2]}};
  long done = 0;  // steps the state has taken
  bool in_run = mask.marked[static_cast<std::size_t>(bidx)] != 0;
  if (in_run) visit(static_cast<std::size_t>(w.idx));
  // The steps below `cut` per axis; false when a crossing is within kTie of it.
  const auto countBelow = [&w](double cut, long k[3]) {
    for (int ax = 0; ax < 3; ++ax) {
      const double t0 = w.t_max[ax], dt = w.t_delta[ax];
      long n = 0;
      if (w.rem[ax] > 0 && cut > t0) {
        n = std::clamp(static_cast<long>(std::ceil((cut - t0) / dt)), 0L, w.rem[ax]);
        while (n > 0 && t0 + static_cast<double>(n - 1) * dt >= cut) --n;
        while (n < w.rem[ax] && t0 + static_cast<double>(n) * dt < cut) ++n;
        if (n > 0 && t0 + static_cast<double>(n - 1) * dt > cut - kTie) return false;
      }
      if (n < w.rem[ax] && t0 + static_cast<double>(n) * dt < cut + kTie) return false;
      k[ax] = n;
    }
    return true;
  };
  // Step j of an axis (0-based) crosses into its next block for j = jn, jn + B, ...; the
  // crossings' parameters are followed as running sums of B t_delta (in registers: vx, vy, vz).
  long jn[3], left[3], bs[3];
  double bd[3], vn[3];  // vn: the first block crossing per axis (then vx, vy, vz)
  for (int ax = 0; ax < 3; ++ax) {
    const long in_block = w.sv[ax] % B;
    jn[ax] = w.step[ax] > 0 ? B - 1 - in_block : in_block;
    left[ax] = w.rem[ax] > jn[ax] ? (w.rem[ax] - 1 - jn[ax]) / B + 1 : 0;
    bd[ax] = static_cast<double>(B) * w.t_delta[ax];
    bs[ax] = w.step[ax] * bstride[ax];
    vn[ax] = left[ax] > 0 ? w.t_max[ax] + static_cast<double>(jn[ax]) * w.t_delta[ax] : inf;
  }
  double vx = vn[0], vy = vn[1], vz = vn[2];
  double v_prev = -inf;
  long run_blocks = 0;  // marked blocks in a row in this run
  const std::uint8_t* const dist = mask.distance.empty() ? nullptr : mask.distance.data();
  for (;;) {
    // Outside runs, the blocks within chessboard distance D - 1 of this one are unmarked: the
    // crossings before the ray leaves that cube (the D-th crossing of some axis) are skipped at once.
    if (!in_run && dist) {
      const long D = dist[static_cast<std::size_t>(bidx)];
      if (D >= 2) {
        const double ex = left[0] >= D ? vx + static_cast<double>(D - 1) * bd[0] : inf;
        const double ey = left[1] >= D ? vy + static_cast<double>(D - 1) * bd[1] : inf;
        const double ez = left[2] >= D ? vz + static_cast<double>(D - 1) * bd[2] : inf;
        const double t_exit = std::min(ex, std::min(ey, ez));
        if (t_exit == inf) return static_cast<std::size_t>(w.take + 1);  // the rest stays in the cube
        double* const vv[3] = {&vx, &vy, &vz};
        for (int i = 0; i < 3; ++i) {
          double& vi = *vv[i];
          if (!(vi < t_exit)) continue;
          long c = std::min(D - 1, left[i]);  // crossings below t_exit: at most D - 1
          while (c > 1 && vi + static_cast<double>(c - 1) * bd[i] >= t_exit) --c;
          v_prev = std::max(v_prev, vi + static_cast<double>(c - 1) * bd[i]);
          bidx += c * bs[i];
          jn[i] += c * B;
          left[i] -= c;
          vi = left[i] > 0 ? vi + static_cast<double>(c) * bd[i] : inf;
        }
      }
    }
    int ax;
    double v;
    if (vx < vy) {
      if (vx < vz) ax = 0, v = vx;
      else ax = 2, v = vz;
    } else if (vy < vz) {
      ax = 1, v = vy;
    } else {
      ax = 2, v = vz;
    }
    if (v == inf) break;  // no more blocks
    // A crossing within kTie of another block crossing (the next ones or the last one) may come
    // in either order: the walk goes on voxel by voxel there.
    const int close = (vx - v < kTie) + (vy - v < kTie) + (vz - v < kTie);
    const bool near_tie = close > 1 || v - v_prev < kTie;
    v_prev = v;
    bidx += bs[ax];
    const bool marked = near_tie || mask.marked[static_cast<std::size_t>(bidx)] != 0;
    // In long runs (most of the grid unknown) following the blocks costs more than it saves.
    run_blocks = marked && in_run ? run_blocks + 1 : 0;
    if (run_blocks > kLongRun) break;
    if (marked != in_run) {
      long k[3];
      bool clean = countBelow(v - 2.0 * kTie, k);
      // A run ends only where this crossing is the next one of its axis and no other axis
      // crosses within kTie of it (such a crossing may come first, in the marked block).
      if (clean && in_run) {
        clean = k[ax] == jn[ax];
        for (int i = 0; i < 3; ++i)
          if (i != ax && k[i] < w.rem[i] && w.t_max[i] + static_cast<double>(k[i]) * w.t_delta[i] < v + kTie) clean = false;
      }
      if (clean) {
        if (in_run) {  // the run ends before this crossing
          detail::walkSteps(s, w, std::min(k[0] + k[1] + k[2], w.take) - done, visit);
        } else {  // a run starts before it: move the state on by the skipped steps
          if (k[0] + k[1] + k[2] >= w.take) return static_cast<std::size_t>(w.take + 1);  // the walk ends before
          for (int i = 0; i < 3; ++i) {
            const long moved = k[i] - (w.rem[i] - s.r[i]);
            s.idx += moved * w.sstride[i];
            s.r[i] -= moved;
            s.t[i] = s.r[i] == 0 ? inf : detail::advanceSum(s.t[i], w.t_delta[i], moved);
          }
        }
        done = std::min(k[0] + k[1] + k[2], w.take);
        in_run = marked;
      } else if (!in_run) {  // no clean cut: walk on from the last exact state
        in_run = true;
      }
    }
    jn[ax] += B;
    if (ax == 0) vx = --left[0] > 0 ? vx + bd[0] : inf;
    else if (ax == 1) vy = --left[1] > 0 ? vy + bd[1] : inf;
    else vz = --left[2] > 0 ? vz + bd[2] : inf;
  }
  if (in_run) detail::walkSteps(s, w, w.take - done, visit);
  return static_cast<std::size_t>(w.take + 1);
}

}  // namespace ess::nbs
