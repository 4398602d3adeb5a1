#pragma once
// The approximated static model update (thesis Sec. 3.4.3): the terrestrial scans are not
// available during the run, so each one is estimated from the dynamic (LiDAR) model.

#include "ess/raycast/state_grid.hpp"

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace ess::nbs {

struct StaticEstimateStats {
  std::size_t scans = 0;             ///< origins estimated
  std::size_t voxels_tested = 0;     ///< dynamic Occupied voxels with centre within [min, max] range
  std::size_t voxels_enclosed = 0;   ///< of those, rejected at once: every face neighbour a ray could
                                     ///< enter them through is Occupied (exact early out)
  std::size_t casts = 0;             ///< rays the visibility test casts, as the one-at-a-time
                                     ///< reference counts them (the fast exact test casts fewer)
  std::size_t voxels_visible = 0;    ///< tested voxels found visible (summed over origins)
  std::size_t voxels_occupied = 0;   ///< static voxels that became Occupied
  std::size_t voxels_freed = 0;      ///< static voxels that became Free (from Unknown)
  std::size_t skipping_scans = 0;    ///< origins whose walks skipped the settled blocks
  std::size_t exact_scans = 0;       ///< origins tested by pk::ExactVisibility
};

struct StaticEstimateOptions {
  /// true (the thesis: "the traversed voxels are marked as empty"): the voxels along a successful
  /// ray become Free whether the dynamic model knows them as Free or not. false: only voxels Free
  /// in the dynamic model become Free (Unknown ones stay Unknown): fewer free voxels, but none
  /// that the LiDAR never saw (on the factory, unseen floor voxels between the LiDAR's rings along
  /// grazing rays are the bulk of the wrongly freed ones).
  bool carve_unknown = true;
  /// true: the walks of the visible voxels' rays skip the 8^3 blocks where carving can change no
  /// voxel (no static Unknown voxel that may become Free), with the plain walk's grid and stats
  /// (forEachVoxelOnSegmentIn), while fewer than half the blocks hold such a voxel.
  bool skip_settled_blocks = true;
  /// true: the visibility test runs as pk::ExactVisibility (the same verdicts and the same first
  /// visible sample per voxel as the casts, bit for bit, with most hidden voxels proven hidden
  /// without a ray) where it applies (ExactVisibility::handles); false: every test is cast.
  bool exact_visibility = true;
};

/// Estimates the terrestrial scan from `scanner_origin` and writes it into `static_model`.
///
/// Every Occupied voxel of `dynamic` whose centre is within [min_range_m, max_range_m] of the
/// origin is tested exactly as pk::visibility3DReverse does (DenseRayCaster casts from the origin
/// towards its centre, then towards 8 points 0.001 voxel inside its corners, each with max range
/// (distance + one voxel); visible when a cast's first occupied voxel is the voxel itself). The
/// casts run in the dynamic model with unknown space passed through (stop_at_unknown = false):
/// the LiDAR model is incomplete, and an unknown voxel is not evidence of an obstacle, as in the
/// thesis, which casts in the dynamic model. A visible voxel becomes Occupied in `static_model`,
/// and the voxels along its successful ray (origin to that sample point, the voxel itself
/// excluded; forEachVoxelOnSegment) become Free there unless Occupied in `static_model` or in
/// `dynamic` (the latter only at exact ties between the two traversals), and, with
/// options.carve_unknown false, unless Unknown in `dynamic`. An origin inside an
/// Occupied dynamic voxel sees nothing beyond that voxel.
///
/// The test runs as pk::ExactVisibility where it applies (options.exact_visibility): the same
/// verdicts and the same first visible sample per voxel as the casts, bit for bit, so the same
/// grids and stats (casts counted as the casts would make them).
///
/// The visibility depends on `dynamic` only, so estimates from several origins commute. Both grids
/// must share one geometry (std::invalid_argument otherwise).
StaticEstimateStats estimateStaticScan(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                       const Eigen::Vector3d& scanner_origin, double min_range_m,
                                       double max_range_m, const StaticEstimateOptions& options = {});

namespace detail {
/// estimateStaticScan with its casts made one at a time (DenseRayCaster::cast with each cast's own
/// max range), as it was before the casts were batched: the reference the batched one is tested
/// and benchmarked against (the same grid and stats).
StaticEstimateStats estimateStaticScanOneRayAtATime(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                                    const Eigen::Vector3d& scanner_origin, double min_range_m,
                                                    double max_range_m, const StaticEstimateOptions& options = {});
}  // namespace detail

/// estimateStaticScan for each origin in turn (the first approximation, done once for all PK SPs
/// after they are scanned); the stats are summed. The fast exact test's per-grid part
/// (pk::ExactVisibility over `dynamic`) is built once for all origins.
StaticEstimateStats estimateStaticScans(const raycast::StateGrid& dynamic, raycast::StateGrid& static_model,
                                        const std::vector<Eigen::Vector3d>& scanner_origins, double min_range_m,
                                        double max_range_m, const StaticEstimateOptions& options = {});

/// The model the NBS gain is counted in when the LiDAR's free space is trusted (beyond the thesis,
/// its Sec. 5.1 asks for a better empty-voxel estimate): `static_model` with every voxel that is
/// Unknown there but Free in `dynamic` made Free. A gain ray then passes through air the LiDAR saw
/// empty and counts only voxels that may still hold a surface the terrestrial scanner has not
/// covered (Occupied in the LiDAR model but not yet in the static one, or unknown to both).
/// Both grids must share one geometry (std::invalid_argument otherwise).
raycast::StateGrid gainModel(const raycast::StateGrid& static_model, const raycast::StateGrid& dynamic);

}  // namespace ess::nbs
