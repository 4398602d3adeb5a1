#pragma once
// Visibility of a scanning-position candidate (Sec. 3.3.2, 3.3.3): which cells (2D) or occupied
// voxels (3D) a scanner placed there would see.

#include "ess/raycast/ray_caster.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/world/projection.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace ess::pk {

/// A set over a fixed universe (grid cells or occupied-voxel ids) as a bitset.
class BitSet {
 public:
  BitSet() = default;
  explicit BitSet(std::size_t n) : n_(n), words_((n + 63) / 64, 0) {}
  std::size_t universe() const { return n_; }
  void set(std::size_t i) { words_[i >> 6] |= (1ULL << (i & 63)); }
  bool test(std::size_t i) const { return (words_[i >> 6] >> (i & 63)) & 1ULL; }
  std::size_t count() const;
  /// |this \ other|
  std::size_t countNotIn(const BitSet& other) const;
  void unite(const BitSet& other);
  void intersect(const BitSet& other);
  bool isSubsetOf(const BitSet& other) const;
  std::vector<std::size_t> members() const;
  const std::vector<std::uint64_t>& words() const { return words_; }

 private:
  std::size_t n_ = 0;
  std::vector<std::uint64_t> words_;
};

enum class CircleMethod {
  Bresenham,       ///< midpoint circle, one octant mirrored (dense, slow for large radii)
  AngleIncrement,  ///< eq. 3.1-3.2: (floor(R cos t), floor(R sin t)) for t in [-180, 180) deg
};

/// Precomputed 2D rays from (0, 0): each ray is the Bresenham line to one circle point.
struct RayTable2D {
  std::vector<std::vector<Eigen::Vector2i>> rays;  ///< cell offsets in traversal order, origin excluded
  int radius_cells = 0;
};
RayTable2D buildRayTable(CircleMethod method, int radius_cells, double angle_res_deg = 0.5);
/// The circumference points of a circle of `radius_cells` (duplicates removed, angular order).
std::vector<Eigen::Vector2i> circlePoints(CircleMethod method, int radius_cells, double angle_res_deg = 0.5);
/// Bresenham's line from (0, 0) to `end`, excluding (0, 0), including `end`.
std::vector<Eigen::Vector2i> bresenhamLine(const Eigen::Vector2i& end);

/// 2D visited cells from `center`: each ray's cells up to and including the first occupied one;
/// cells nearer than `min_range_cells` are not counted, and a ray whose first occupied cell is
/// nearer than that adds nothing. Universe: all cells of `grid` (linear index j * width + i).
BitSet visibility2D(const world::Grid2D& grid, const RayTable2D& table, const Eigen::Vector2i& center,
                    double min_range_cells);

/// The occupied voxels that count (the universe of 3D coverage): every occupied voxel whose centre
/// z lies in [z_min_m, z_max_m]. Ids are dense 0..n-1 in linear-index order.
class OccupiedIndex {
 public:
  /// `lookup` false: no idOf() table (4 bytes a grid voxel), for users that walk the ids in order.
  OccupiedIndex(const raycast::StateGrid& grid, double z_min_m, double z_max_m, bool lookup = true);
  std::size_t size() const { return voxels_.size(); }
  /// Id of the voxel with linear index `lin`, or -1 when it is not counted (built with lookup).
  std::int32_t idOf(std::size_t lin) const { return id_of_[lin]; }
  const Eigen::Vector3i& voxel(std::size_t id) const { return voxels_[id]; }

 private:
  std::vector<std::int32_t> id_of_;
  std::vector<Eigen::Vector3i> voxels_;
};

/// Forward 3D visibility (eq. 3.3-3.5): cast every direction from `origin`; the first occupied
/// voxel of each ray, when at least min_range_m away and counted, is visible.
BitSet visibility3DForward(const raycast::RayCaster& caster, const OccupiedIndex& index,
                           const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                           double min_range_m, double max_range_m);

/// The terrestrial scanner's exact special case (Sec. 3.3.3): every counted voxel within
/// [min_range_m, max_range_m] of `origin` is tested by casting from the origin towards sample
/// points inside it (its centre, then 8 points 0.001 voxel inside its corners); it is visible when a cast's
/// first occupied voxel is the voxel itself.
BitSet visibility3DReverse(const raycast::RayCaster& caster, const OccupiedIndex& index,
                           const Eigen::Vector3d& origin, double min_range_m, double max_range_m);

/// Counters of one ExactVisibility::visibleFrom call (what the fast path saved).
struct ExactVisibilityStats {
  std::size_t in_range = 0;       ///< counted voxels within [min_range, max_range]
  std::size_t hidden_faces = 0;   ///< rejected without a ray: every face a ray could enter by is occupied
  std::size_t casts = 0;          ///< rays cast (each one as visibility3DReverse casts it)
  std::size_t proven_blocked = 0; ///< rays skipped: they pass through the inside of a known occupied voxel
  std::size_t visible = 0;
  std::size_t casts_visible = 0;  ///< casts spent on voxels found visible
  std::size_t hidden_cone = 0;    ///< hidden without further rays: all 9 sample rays pass inside occupied voxels
  std::size_t walk_steps = 0;     ///< voxel steps of the casts (from where the depth bound starts them)
  std::size_t exact_casts = 0;    ///< casts that met a possible tie and were cast by raycast::DenseRayFan
  std::size_t depth_writes = 0;   ///< boxes written into the depth bound
  std::size_t hidden_cover = 0;   ///< hidden without a ray: each sample ray's direction meets an occupied box well before
};

/// The terrestrial scanner's exact voxel-to-SP visibility (Sec. 3.3.3) with the visible sets of
/// visibility3DReverse on a DenseRayCaster over the same grid, bit for bit, but faster (on grids
/// with unknown voxels too: like the casts, every proof treats them as free). Each proof
/// of "blocked" below rests on one fact: a traversal follows its float ray to within micrometres
/// and stops at the first occupied voxel, so where the ray passes 1 % of a voxel inside occupied
/// voxels before its sample point (and a voxel diagonal before it, or in voxels other than the
/// target) the traversal is in one of them there and never reaches the target.
///  - a voxel whose faces towards the origin (those a ray to one of its sample points can enter
///    by) all touch occupied voxels is hidden without a ray: the traversal steps face by face;
///  - cover bound: a per-origin cube map (6 x 256 x 256 bins) holds per bin an upper bound of the
///    distance by which every ray in it passes 1 % inside an occupied box (the grid's occupied
///    voxels merged into boxes write their near faces, shrunk by 1 %); a voxel whose 9 sample
///    directions all have a bound a voxel diagonal below their length is hidden without a ray;
///  - shadow cone: when the 9 sample points, scaled towards the origin to where the ray to the
///    centre runs through an occupied voxel met by an earlier ray (its middle, its mid-planes or
///    that ray's hit distance), fit 1 % inside occupied voxels other than the target, the voxel
///    is hidden; a single sample ray is blocked without casting by the same test at one point;
///  - the rays that remain are cast as visibility3DReverse casts them (same float origin,
///    direction, range and traversal: castRay's crossings and tie rule), but each starts where a
///    per-origin depth bound puts it: the same cube map with a mip pyramid holding per bin a lower
///    bound of the distance to the first occupied voxel a ray can enter (each 2 x 2 x 2 brick of
///    occupied voxels with a free face towards the origin writes its distance over the bins its
///    projection covers); the
///    traversal resumes from the crossings t0 + k tdelta there and jumps through the free cubes of
///    a chessboard distance field (crossings recomputed the same way). Where two crossings come
///    within 1e-9 m (a tie whose outcome depends on the last bits of the caster's repeated
///    additions: origins on voxel faces, edges, corners), the ray is cast by
///    raycast::DenseRayFan itself.
/// Origins outside the grid box (or within a voxel of its border) or in an occupied voxel take
/// visibility3DReverse. Precomputes once each counted voxel's free faces, the occupied voxels with
/// a free face, the occupied boxes and the distance field (one byte per voxel); visibleFrom() is
/// const and thread-safe (per-thread cube maps, 4 MB).
class ExactVisibility {
 public:
  ExactVisibility(const raycast::StateGrid& grid, const OccupiedIndex& index);
  /// Whether visibleFrom(origin, ...) takes the fast path on `grid` (the origin inside the grid
  /// box, more than a voxel from its border, not in an occupied voxel); elsewhere it runs
  /// visibility3DReverse itself.
  static bool handles(const raycast::StateGrid& grid, const Eigen::Vector3d& origin);
  /// With `first_sample`, the sample rays are tried in visibility3DReverse's order (centre, then
  /// the corners) and first_sample[id] is the sample whose ray showed voxel id (-1: not visible),
  /// the one visibility3DReverse stops at (the static model's estimate carves towards it).
  BitSet visibleFrom(const Eigen::Vector3d& origin, double min_range_m, double max_range_m,
                     ExactVisibilityStats* stats = nullptr, std::vector<std::int8_t>* first_sample = nullptr) const;

 private:
  /// The occupied voxels with a free face neighbour in the grid (those a traversal can enter) of
  /// one brick of the grid: the voxel box around them and the union of their free faces.
  struct Boundary {
    std::int32_t lo[3], hi[3];  ///< voxel indices, inclusive
    std::uint8_t free_faces;    ///< bit 2a (-a face) and 2a+1 (+a face)
  };
  const raycast::StateGrid& grid_;
  const OccupiedIndex& index_;
  std::vector<std::uint8_t> free_faces_;  ///< per id: bit 2a (-a face) and 2a+1 (+a face) not occupied
  std::vector<Boundary> boundary_;        ///< every occupied voxel of the grid with a free face
  std::vector<std::uint8_t> dist_;        ///< per voxel: 0 occupied, else chessboard distance to one (<= 255)
  /// The grid's occupied voxels merged greedily into boxes (x runs, then y, then z).
  struct Solid {
    std::int32_t lo[3], hi[3];  ///< voxel indices, inclusive
  };
  std::vector<Solid> solids_;
};

}  // namespace ess::pk
