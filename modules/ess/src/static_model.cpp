// Approximated static model update (thesis Sec. 3.4.3): the visibility test of
// pk::visibility3DReverse, run in the dynamic model, with the visible voxels and their rays
// written into the static model.
//
// Work is restricted to the grid rows that intersect the range sphere (x range per row from the
// circle equation), and a voxel whose possible entry neighbours are all Occupied is rejected
// without casting: a DDA walk enters a voxel v from a face neighbour v - step_a e_a, only along an
// axis a where the origin's voxel differs from v (a straight walk never leaves and re-enters a
// slab), so when all of those neighbours are Occupied every cast stops before v. That rejection is
// exact (it only skips casts that would fail).
#include "ess/nbs/static_model.hpp"

#include "ess/nbs/coverage.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/raycast/ray_caster.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ess::nbs {

namespace {

constexpr std::uint8_t kFree = static_cast<std::uint8_t>(raycast::VoxelState::Free);
constexpr std::uint8_t kOcc = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
constexpr std::uint8_t kUnk = static_cast<std::uint8_t>(raycast::VoxelState::Unknown);

}  // namespace

StaticEstimateStats estimateStaticScan(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                       const Eigen::Vector3d& o, double min_range_m, double max_range_m,
                                       const StaticEstimateOptions& options) {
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
      for (int i = i0; i <= i1; ++i) {
        if (dyn[row + static_cast<std::size_t>(i)] != kOcc) continue;
        const Eigen::Vector3i v(i, j, k);
        const Eigen::Vector3d c = g.center(v);
        const double dist = (c - o).norm();
        if (dist < min_range_m || dist > max_range_m) continue;
        ++st.voxels_tested;
        if (early_out && enclosed(v)) {
          ++st.voxels_enclosed;
          continue;
        }
        for (int smp = 0; smp < 9; ++smp) {
          const Eigen::Vector3d p =
              smp == 0 ? c
                       : Eigen::Vector3d(c + Eigen::Vector3d((smp - 1) & 1 ? corner : -corner,
                                                             (smp - 1) & 2 ? corner : -corner,
                                                             (smp - 1) & 4 ? corner : -corner));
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
  st.voxels_freed = freed;
  return st;
}

StaticEstimateStats estimateStaticScans(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                        const std::vector<Eigen::Vector3d>& origins, double min_range_m,
                                        double max_range_m, const StaticEstimateOptions& options) {
  StaticEstimateStats total;
  for (const auto& o : origins) {
    const auto s = estimateStaticScan(dynamic, static_model, o, min_range_m, max_range_m, options);
    total.scans += s.scans;
    total.voxels_tested += s.voxels_tested;
    total.voxels_enclosed += s.voxels_enclosed;
    total.casts += s.casts;
    total.voxels_visible += s.voxels_visible;
    total.voxels_occupied += s.voxels_occupied;
    total.voxels_freed += s.voxels_freed;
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
