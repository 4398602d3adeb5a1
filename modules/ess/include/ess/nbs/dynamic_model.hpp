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
  std::vector<std::uint64_t> rep_voxels_;                     // endpoint voxels marked this scan
};

// ---------------------------------------------------------------------------------------------
// Implementation of forEachVoxelOnSegment.

template <class Visit>
std::size_t forEachVoxelOnSegment(const world::GridGeometry& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  bool include_end, Visit&& visit) {
  const double inf = std::numeric_limits<double>::infinity();
  double pa[3], pb[3], d[3];
  long n[3];
  for (int ax = 0; ax < 3; ++ax) {
    // The same expression as GridGeometry::voxelOf, so that a's and b's voxels agree with it.
    pa[ax] = (a[ax] - g.origin[ax]) / g.resolution;
    pb[ax] = (b[ax] - g.origin[ax]) / g.resolution;
    d[ax] = pb[ax] - pa[ax];
    n[ax] = g.size[ax];
    if (n[ax] <= 0) return 0;
  }
  // Clip the segment (parameter t in [0, 1]) to the grid box [0, n) in voxel units.
  double t0 = 0.0, t1 = 1.0;
  for (int ax = 0; ax < 3; ++ax) {
    if (d[ax] == 0.0) {
      if (!(pa[ax] >= 0.0 && pa[ax] < static_cast<double>(n[ax]))) return 0;
      continue;
    }
    double ta = (0.0 - pa[ax]) / d[ax], tb = (static_cast<double>(n[ax]) - pa[ax]) / d[ax];
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) t0 = ta;
    if (tb < t1) t1 = tb;
  }
  if (!(t0 <= t1)) return 0;  // misses the box (or NaN)
  const bool end_inside = t1 >= 1.0;
  long sv[3], ev[3];
  for (int ax = 0; ax < 3; ++ax) {
    const double s = t0 > 0.0 ? pa[ax] + t0 * d[ax] : pa[ax];
    const double e = end_inside ? pb[ax] : pa[ax] + t1 * d[ax];
    sv[ax] = std::clamp(static_cast<long>(std::floor(s)), 0L, n[ax] - 1);
    ev[ax] = std::clamp(static_cast<long>(std::floor(e)), 0L, n[ax] - 1);
  }
  if (!end_inside) include_end = true;  // the exit voxel is not b's voxel
  long rem[3], stride[3] = {1, n[0], n[0] * n[1]};
  long sstride[3];
  double t_max[3], t_delta[3];
  long steps = 0;
  for (int ax = 0; ax < 3; ++ax) {
    const int step = d[ax] > 0.0 ? 1 : (d[ax] < 0.0 ? -1 : 0);
    rem[ax] = step == 0 ? 0 : std::max(0L, (ev[ax] - sv[ax]) * step);
    sstride[ax] = step * stride[ax];
    if (rem[ax] > 0) {
      t_max[ax] = (static_cast<double>(sv[ax] + (step > 0 ? 1 : 0)) - pa[ax]) / d[ax];
      t_delta[ax] = 1.0 / std::fabs(d[ax]);
    } else {
      t_max[ax] = inf;
      t_delta[ax] = 0.0;
    }
    steps += rem[ax];
  }
  long idx = sv[0] + sv[1] * stride[1] + sv[2] * stride[2];
  // Voxels visited: the start voxel, then one per step; the last step (into b's voxel) is not
  // taken unless include_end.
  const long take = include_end ? steps : steps - 1;
  if (take < 0) return 0;
  visit(static_cast<std::size_t>(idx));
  double tx = t_max[0], ty = t_max[1], tz = t_max[2];
  long rx = rem[0], ry = rem[1], rz = rem[2];
  for (long i = 0; i < take; ++i) {
    if (tx < ty) {
      if (tx < tz) {
        idx += sstride[0];
        tx = --rx > 0 ? tx + t_delta[0] : inf;
      } else {
        idx += sstride[2];
        tz = --rz > 0 ? tz + t_delta[2] : inf;
      }
    } else if (ty < tz) {
      idx += sstride[1];
      ty = --ry > 0 ? ty + t_delta[1] : inf;
    } else {
      idx += sstride[2];
      tz = --rz > 0 ? tz + t_delta[2] : inf;
    }
    visit(static_cast<std::size_t>(idx));
  }
  return static_cast<std::size_t>(take + 1);
}

}  // namespace ess::nbs
