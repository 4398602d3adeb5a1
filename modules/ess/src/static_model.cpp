// Approximated static model update (thesis Sec. 3.4.3): the visibility test of
// pk::visibility3DReverse, run in the dynamic model, with the visible voxels and their rays
// written into the static model.
//
// Work is restricted to the grid rows that intersect the range sphere (x range per row from the
// circle equation), and a voxel whose possible entry neighbours are all Occupied is rejected
// without casting: a DDA walk enters a voxel v from a face neighbour v - step_a e_a, only along an
// axis a where the origin's voxel differs from v (a straight walk never leaves and re-enters a
// slab), so when all of those neighbours are Occupied every cast stops before v. That rejection is
// exact (it only skips casts that would fail). Where pk::ExactVisibility handles the origin, the
// test runs as it (the casts' verdicts and first visible samples, bit for bit, most hidden voxels
// proven hidden without a ray); elsewhere the casts are batched through castMany (castChunk).
#include "ess/nbs/static_model.hpp"

#include "ess/nbs/coverage.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/pk/visibility.hpp"
#include "ess/raycast/ray_caster.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>

namespace ess::nbs {

namespace {

constexpr std::uint8_t kFree = static_cast<std::uint8_t>(raycast::VoxelState::Free);
constexpr std::uint8_t kOcc = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
constexpr std::uint8_t kUnk = static_cast<std::uint8_t>(raycast::VoxelState::Unknown);

}  // namespace

namespace {

// The sample points of a voxel's visibility test: its centre, then 8 points 0.001 voxel inside
// its corners (as pk::visibility3DReverse).
Eigen::Vector3d samplePoint(const Eigen::Vector3d& c, int smp, double corner) {
  return smp == 0 ? c
                  : Eigen::Vector3d(c + Eigen::Vector3d((smp - 1) & 1 ? corner : -corner, (smp - 1) & 2 ? corner : -corner,
                                                        (smp - 1) & 4 ? corner : -corner));
}

// A voxel to test: its grid index and its centre.
struct Candidate {
  std::size_t idx;
  Eigen::Vector3d c;
};

// The casts of a chunk of candidates, batched through castMany: all centres first, then the next
// sample of every voxel not yet seen, and so on. found[k] is the first sample of candidate k whose
// cast meets the voxel (-1: none), casts[k] the casts made for it; as the one-at-a-time loop.
//
// One max range serves every cast of the batch: R = max_range + 2 voxels, at least each cast's own
// (distance + one voxel). That gives the same verdict: a sample point lies in its voxel v, every
// voxel the walk enters up to v is entered no farther than the point, so its centre lies within
// (distance + 0.87 voxel), under either limit; both walks are the same voxel sequence up to the
// first Occupied one, and the verdict is whether that is v.
void castChunk(const raycast::DenseRayCaster& caster, const world::GridGeometry& g, const Eigen::Vector3d& o,
               double max_range_m, double corner, const std::vector<Candidate>& cand, std::vector<int>& found,
               std::vector<std::uint8_t>& casts) {
  const std::size_t n = cand.size();
  found.assign(n, -1);
  casts.assign(n, 0);
  std::vector<std::uint32_t> active(n), next;
  for (std::size_t k = 0; k < n; ++k) active[k] = static_cast<std::uint32_t>(k);
  std::vector<Eigen::Vector3f> dirs;
  std::vector<std::uint32_t> which;
  std::vector<raycast::RayHit> hits;
  raycast::CastQuery q;
  q.max_range_m = max_range_m + 2.0 * g.resolution;
  q.stop_at_unknown = false;
  for (int smp = 0; smp < 9 && !active.empty(); ++smp) {
    dirs.clear();
    which.clear();
    for (const std::uint32_t k : active) {
      const Eigen::Vector3d d = samplePoint(cand[k].c, smp, corner) - o;
      const double len = d.norm();
      if (len <= 0) continue;  // the one-at-a-time loop stops testing this voxel
      dirs.push_back((d / len).cast<float>());
      which.push_back(k);
      ++casts[k];
    }
    caster.castMany(o, dirs, q, hits);
    next.clear();
    for (std::size_t j = 0; j < which.size(); ++j) {
      const std::uint32_t k = which[j];
      const raycast::RayHit& h = hits[j];
      if (h.kind == raycast::HitKind::Occupied && g.index(h.voxel) == cand[k].idx) found[k] = smp;
      else next.push_back(k);
    }
    active.swap(next);
  }
}

constexpr std::size_t kChunk = 32768;  // candidates per castChunk

// The blocks where an estimate's carving may change a voxel: a static Unknown voxel whose dynamic
// state lets it become Free (not Occupied, and not Unknown unless carve_unknown). During an
// estimate voxels only go from Unknown to Free or Occupied, so the mask made before it holds all
// through. 8 voxels of a row at a time: for bytes 0..2, b == 2 is bit 1 and not bit 0, b == 1 bit 0
// and not bit 1.
void markCarvable(const raycast::StateGrid& sta, const raycast::StateGrid& dyn, bool carve_unknown, BlockMask& m) {
  constexpr std::uint64_t kLow = 0x0101010101010101ULL;
  const std::uint8_t* const s = sta.data().data();
  const std::uint8_t* const d = dyn.data().data();
  m.markWhere(sta.geometry(), [s, d, carve_unknown](std::size_t at, long n) {
    const std::uint64_t sw = BlockMask::loadVoxels(s + at, n), dw = BlockMask::loadVoxels(d + at, n);
    const std::uint64_t unk = (sw >> 1) & ~sw & kLow;
    const std::uint64_t keep = (dw & ~(dw >> 1) & kLow) | (carve_unknown ? 0 : (dw >> 1) & ~dw & kLow);
    return unk & ~keep;
  });
}

// The fast exact test's per-grid part (pk::ExactVisibility over every Occupied voxel of the
// dynamic model), built on first use and shared by the estimates from several origins.
class ExactTest {
 public:
  explicit ExactTest(const raycast::StateGrid& dynamic) : dynamic_(dynamic) {}
  const pk::OccupiedIndex& index() { return build(), *index_; }
  const pk::ExactVisibility& exact() { return build(), *exact_; }

 private:
  void build() {
    if (exact_) return;
    constexpr double kAll = std::numeric_limits<double>::infinity();
    index_ = std::make_unique<pk::OccupiedIndex>(dynamic_, -kAll, kAll, false);  // ids walked in order
    exact_ = std::make_unique<pk::ExactVisibility>(dynamic_, *index_);
  }
  const raycast::StateGrid& dynamic_;
  std::unique_ptr<pk::OccupiedIndex> index_;
  std::unique_ptr<pk::ExactVisibility> exact_;
};

StaticEstimateStats estimateImpl(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                 const Eigen::Vector3d& o, double min_range_m, double max_range_m,
                                 const StaticEstimateOptions& options, bool batched, ExactTest* shared = nullptr) {
  if (!sameGeometry(dynamic.geometry(), static_model.geometry()))
    throw std::invalid_argument("estimateStaticScan: the dynamic and static models have different geometries");
  StaticEstimateStats st;
  st.scans = 1;
  const world::GridGeometry& g = dynamic.geometry();
  if (g.numVoxels() == 0 || !(max_range_m >= 0.0) || !o.allFinite()) return st;
  const std::uint8_t* const dyn = dynamic.data().data();
  std::uint8_t* const sta = static_model.data().data();
  const raycast::DenseRayCaster caster(dynamic);
  const double res = g.resolution, corner = 0.499 * res;

  // The origin's voxel as the caster computes it (float origin); the early out is only used when
  // it agrees with the double-precision voxel.
  Eigen::Vector3i ov;
  for (int a = 0; a < 3; ++a)
    ov[a] = static_cast<int>(static_cast<long>(std::floor(static_cast<double>(static_cast<float>(o[a])) * (1.0 / res))) -
                             std::lround(g.origin[a] / res));
  const bool early_out = ov == g.voxelOf(o);

  const auto enclosed = [&](const Eigen::Vector3i& v) {
    bool any = false;
    for (int a = 0; a < 3; ++a) {
      if (v[a] == ov[a]) continue;
      Eigen::Vector3i nb = v;
      nb[a] += v[a] > ov[a] ? -1 : 1;
      if (!g.contains(nb) || dyn[g.index(nb)] != kOcc) return false;
      any = true;
    }
    return any;
  };

  std::size_t freed = 0;
  // Voxels of `dynamic` in these states are never freed: Occupied, and Unknown unless carve_unknown.
  const std::uint8_t keep_unknown = options.carve_unknown ? kOcc : kUnk;
  const auto carve = [&freed, dyn, sta, keep_unknown](std::size_t idx) {
    if (dyn[idx] == kOcc || dyn[idx] == keep_unknown || sta[idx] == kOcc) return;
    freed += sta[idx] == kUnk;
    sta[idx] = kFree;
  };

  // The walks of the visible voxels skip the blocks where they can change nothing (batched only:
  // the one-at-a-time reference keeps the plain walk).
  BlockMask mask;
  const BlockMask* skip = nullptr;
  if (batched && options.skip_settled_blocks) {
    markCarvable(static_model, dynamic, options.carve_unknown, mask);
    if (mask.prepareSkipping()) skip = &mask;
  }
  st.skipping_scans = skip ? 1 : 0;
  const auto walk = [&](const Eigen::Vector3d& p) {
    if (skip) forEachVoxelOnSegmentIn(g, *skip, o, p, false, carve);
    else forEachVoxelOnSegment(g, o, p, false, carve);
  };

  // The fast exact test (pk::ExactVisibility, the reference's verdicts and first samples bit for
  // bit) where it applies; its results are applied in the enumeration order below, as the casts'.
  const pk::OccupiedIndex* occupied = nullptr;
  std::vector<std::int8_t> first_sample;
  std::unique_ptr<ExactTest> own;
  if (batched && options.exact_visibility && pk::ExactVisibility::handles(dynamic, o)) {
    if (!shared) shared = (own = std::make_unique<ExactTest>(dynamic)).get();
    shared->exact().visibleFrom(o, min_range_m, max_range_m, nullptr, &first_sample);
    occupied = &shared->index();
    st.exact_scans = 1;
  }
  // The casts the reference makes for a voxel no sample ray shows: one per sample, up to a sample
  // point at the origin itself (where it stops).
  const auto hiddenCasts = [&](const Eigen::Vector3d& c) {
    std::size_t n = 0;
    for (int smp = 0; smp < 9 && (samplePoint(c, smp, corner) - o).norm() > 0; ++smp) ++n;
    return n;
  };

  // Batched: the candidates in enumeration order, cast a chunk at a time (castChunk), then their
  // results applied in that order, as the one-at-a-time loop applies them.
  std::vector<Candidate> chunk;
  std::vector<int> found;
  std::vector<std::uint8_t> casts;
  const auto flush = [&] {
    castChunk(caster, g, o, max_range_m, corner, chunk, found, casts);
    for (std::size_t k = 0; k < chunk.size(); ++k) {
      st.casts += casts[k];
      if (found[k] < 0) continue;
      ++st.voxels_visible;
      const std::size_t idx = chunk[k].idx;
      st.voxels_occupied += sta[idx] != kOcc;
      sta[idx] = kOcc;
      walk(samplePoint(chunk[k].c, found[k], corner));
    }
    chunk.clear();
  };
  if (batched) chunk.reserve(kChunk);

  const double max_r2 = max_range_m * max_range_m;
  const auto centre = [&](int i, int a) { return g.origin[a] + (i + 0.5) * res; };
  const auto lo_index = [&](double x, int a) {  // first voxel with centre >= x
    const double u = std::ceil((x - g.origin[a]) / res - 0.5);
    return static_cast<int>(std::clamp(u, 0.0, static_cast<double>(g.size[a])));
  };
  const auto hi_index = [&](double x, int a) {  // last voxel with centre <= x
    const double u = std::floor((x - g.origin[a]) / res - 0.5);
    return static_cast<int>(std::clamp(u, -1.0, static_cast<double>(g.size[a] - 1)));
  };
  const int k0 = lo_index(o.z() - max_range_m, 2), k1 = hi_index(o.z() + max_range_m, 2);
  const int j0 = lo_index(o.y() - max_range_m, 1), j1 = hi_index(o.y() + max_range_m, 1);
  for (int k = k0; k <= k1; ++k) {
    const double dz = centre(k, 2) - o.z();
    for (int j = j0; j <= j1; ++j) {
      const double dy = centre(j, 1) - o.y();
      const double rest = max_r2 - dz * dz - dy * dy;
      if (rest < 0.0) continue;
      const double s = std::sqrt(rest);
      const int i0 = lo_index(o.x() - s, 0), i1 = hi_index(o.x() + s, 0);
      if (i0 > i1) continue;
      const std::size_t row = g.index({0, j, k});
      // The exact test's ids are the Occupied voxels in linear order (all of them): the row's
      // first from a binary search, then one more per Occupied voxel.
      std::size_t next_id = 0;
      if (occupied) {
        const std::size_t from = row + static_cast<std::size_t>(i0);
        std::size_t lo = 0, hi = occupied->size();
        while (lo < hi) {
          const std::size_t mid = lo + (hi - lo) / 2;
          if (g.index(occupied->voxel(mid)) < from) lo = mid + 1;
          else hi = mid;
        }
        next_id = lo;
      }
      for (int i = i0; i <= i1; ++i) {
        if (dyn[row + static_cast<std::size_t>(i)] != kOcc) continue;
        const std::size_t id = next_id++;
        const Eigen::Vector3i v(i, j, k);
        const Eigen::Vector3d c = g.center(v);
        const double dist = (c - o).norm();
        if (dist < min_range_m || dist > max_range_m) continue;
        ++st.voxels_tested;
        if (early_out && enclosed(v)) {
          ++st.voxels_enclosed;
          continue;
        }
        if (occupied) {
          const int smp = first_sample[id];
          if (smp < 0) {
            st.casts += hiddenCasts(c);
            continue;
          }
          st.casts += static_cast<std::size_t>(smp) + 1;
          ++st.voxels_visible;
          const std::size_t idx = row + static_cast<std::size_t>(i);
          st.voxels_occupied += sta[idx] != kOcc;
          sta[idx] = kOcc;
          walk(samplePoint(c, smp, corner));
          continue;
        }
        if (batched) {
          chunk.push_back({row + static_cast<std::size_t>(i), c});
          if (chunk.size() == kChunk) flush();
          continue;
        }
        for (int smp = 0; smp < 9; ++smp) {
          const Eigen::Vector3d p = samplePoint(c, smp, corner);
          const Eigen::Vector3d d = p - o;
          const double len = d.norm();
          if (len <= 0) break;
          raycast::CastQuery q;
          q.max_range_m = len + res;
          q.stop_at_unknown = false;
          ++st.casts;
          const raycast::RayHit h = caster.cast(o, d / len, q);
          if (h.kind == raycast::HitKind::Occupied && h.voxel == v) {
            ++st.voxels_visible;
            const std::size_t idx = row + static_cast<std::size_t>(i);
            st.voxels_occupied += sta[idx] != kOcc;
            sta[idx] = kOcc;
            forEachVoxelOnSegment(g, o, p, false, carve);
            break;
          }
        }
      }
    }
  }
  if (batched && !chunk.empty()) flush();
  st.voxels_freed = freed;
  return st;
}

}  // namespace

StaticEstimateStats estimateStaticScan(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                       const Eigen::Vector3d& o, double min_range_m, double max_range_m,
                                       const StaticEstimateOptions& options) {
  return estimateImpl(dynamic, static_model, o, min_range_m, max_range_m, options, true);
}

StaticEstimateStats detail::estimateStaticScanOneRayAtATime(const raycast::StateGrid& dynamic,
                                                            raycast::StateGrid& static_model, const Eigen::Vector3d& o,
                                                            double min_range_m, double max_range_m,
                                                            const StaticEstimateOptions& options) {
  return estimateImpl(dynamic, static_model, o, min_range_m, max_range_m, options, false);
}


StaticEstimateStats estimateStaticScans(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                        const std::vector<Eigen::Vector3d>& origins, double min_range_m,
                                        double max_range_m, const StaticEstimateOptions& options) {
  StaticEstimateStats total;
  ExactTest shared(dynamic);  // the visibility depends on `dynamic` only, which does not change here
  for (const auto& o : origins) {
    const auto s = estimateImpl(dynamic, static_model, o, min_range_m, max_range_m, options, true, &shared);
    total.scans += s.scans;
    total.voxels_tested += s.voxels_tested;
    total.voxels_enclosed += s.voxels_enclosed;
    total.casts += s.casts;
    total.voxels_visible += s.voxels_visible;
    total.voxels_occupied += s.voxels_occupied;
    total.voxels_freed += s.voxels_freed;
    total.skipping_scans += s.skipping_scans;
    total.exact_scans += s.exact_scans;
  }
  return total;
}

raycast::StateGrid gainModel(const raycast::StateGrid& static_model, const raycast::StateGrid& dynamic) {
  const auto& a = static_model.geometry();
  const auto& b = dynamic.geometry();
  if (a.size != b.size || (a.origin - b.origin).norm() > 1e-9 || a.resolution != b.resolution)
    throw std::invalid_argument("gainModel: the static and dynamic models must share one geometry");
  raycast::StateGrid out(a, raycast::VoxelState::Unknown);
  auto& d = out.data();
  d = static_model.data();
  const auto& dyn = dynamic.data();
  const auto unknown = static_cast<std::uint8_t>(raycast::VoxelState::Unknown);
  const auto free = static_cast<std::uint8_t>(raycast::VoxelState::Free);
  for (std::size_t i = 0; i < d.size(); ++i)
    if (d[i] == unknown && dyn[i] == free) d[i] = free;
  return out;
}

}  // namespace ess::nbs
