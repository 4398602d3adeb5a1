#pragma once
// Environment coverage metric (thesis Sec. 3.6.1, Tab. 3.1, eq. 3.7-3.8): a measured model
// (free / occupied / unknown) against a ground-truth voxel grid (free / occupied).

#include "ess/raycast/state_grid.hpp"
#include "ess/world/voxel_grid.hpp"

#include <cstdint>

namespace ess::nbs {

/// Tab. 3.1. Rows: the measured model's state; columns: the ground truth's.
struct CoverageCounts {
  std::uint64_t H_f = 0;  ///< measured free, truth free
  std::uint64_t H_o = 0;  ///< measured occupied, truth occupied
  std::uint64_t M_f = 0;  ///< measured occupied, truth free
  std::uint64_t M_o = 0;  ///< measured free, truth occupied
  std::uint64_t U_f = 0;  ///< measured unknown, truth free
  std::uint64_t U_o = 0;  ///< measured unknown, truth occupied
  std::uint64_t G_f = 0;  ///< truth free (H_f + M_f + U_f)
  std::uint64_t G_o = 0;  ///< truth occupied (H_o + M_o + U_o)
  /// Truth voxels that are Unknown (should be 0): excluded from every count above.
  std::uint64_t truth_unknown = 0;
};

/// True when both geometries have the same origin, resolution and size.
bool sameGeometry(const world::GridGeometry& a, const world::GridGeometry& b);

/// Counts Tab. 3.1 over every voxel. Throws std::invalid_argument when the geometries differ.
/// One pass over the bytes (SSE2 when available, about 1 ms per million voxels).
CoverageCounts compareModels(const raycast::StateGrid& ground_truth, const raycast::StateGrid& measured);

/// Eq. 3.7: S = (H_o + 0.01 H_f - M_f - M_o) / (G_o + 0.01 G_f), in [-100, 1]; NaN when the
/// denominator is 0.
double similarityS(const CoverageCounts& c);
/// Eq. 3.8: S_M = (H_o - M_f) / G_o, in [-1, 1] (below -1 only with M_f > G_o); NaN when G_o = 0.
double similaritySM(const CoverageCounts& c);

}  // namespace ess::nbs
