#pragma once
// Ray casting behind one interface: the project's dense-grid Amanatides-Woo traversal and OctoMap's
// castRay, so that one typed test suite checks both and benchmarks compare them on the same rays.

#include "ess/raycast/state_grid.hpp"

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace ess::raycast {

enum class HitKind : std::uint8_t {
  Occupied,  ///< the first occupied voxel along the ray
  Unknown,   ///< the first unknown voxel (only when CastQuery::stop_at_unknown)
  MaxRange,  ///< the next voxel's centre is farther than max_range_m
  LeftMap,   ///< the ray left the grid (dense) or reached the key limit (OctoMap)
};

struct RayHit {
  HitKind kind = HitKind::MaxRange;
  Eigen::Vector3i voxel{Eigen::Vector3i::Zero()};  ///< grid index of the hit voxel (Occupied/Unknown)
  float range_m = 0.f;  ///< distance from the origin to the hit voxel's centre
};

struct CastQuery {
  double max_range_m = 60.0;     ///< voxels whose centre is farther are not visited (as OctoMap)
  bool stop_at_unknown = false;  ///< false: unknown space is passed through like free space
};

/// Casts from `origin` along unit `direction`. The voxel holding the origin is tested first (an
/// occupied origin voxel is a hit at range 0), then voxels in traversal order.
class RayCaster {
 public:
  virtual ~RayCaster() = default;
  virtual RayHit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      const CastQuery& query) const = 0;
  /// Many rays from one origin; `out` is resized to `directions.size()`.
  virtual void castMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                        const CastQuery& query, std::vector<RayHit>& out) const;
  virtual std::string name() const = 0;
  /// The grid in which voxel indices are expressed.
  virtual const world::GridGeometry& geometry() const = 0;
};

/// Amanatides-Woo traversal on a dense StateGrid (the hot path of the project). Keeps a reference
/// to the grid, which must outlive the caster.
/// Visits the same voxels as OctoMap's castRay on a tree holding the grid (origin and direction
/// rounded to float as castRay's point3d, same borders and tie rule). MaxRange reports the first
/// voxel whose centre lies beyond the range, LeftMap the first voxel outside the grid. An origin
/// outside the grid is clipped to the grid box: the ray starts in the voxel where it enters (tested
/// like any next voxel, range first) and is LeftMap when it misses the box. Reads the grid in
/// place on every call (no derived state), so the grid may change between calls. Thread-safe.
/// castMany runs rays with the same major axis side by side in SIMD lanes (8 with AVX-512, 4 with
/// AVX2, chosen at run time; 2 with SSE2), with the same IEEE operations, hence the same voxels, as
/// cast(): it returns exactly what repeated cast() calls return. With AVX-512 the rays are also
/// set up 8 at a time and queued per major axis, and freed lanes are refilled inside the lanes'
/// loop (1.8-1.9x one ray at a time on the raycast benchmark's rays, 2026-12-25; 1.3-1.4x
/// without the queue).
class DenseRayCaster final : public RayCaster {
 public:
  explicit DenseRayCaster(const StateGrid& grid);
  RayHit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
              const CastQuery& query) const override;
  void castMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                const CastQuery& query, std::vector<RayHit>& out) const override;
  std::string name() const override { return "dense-dda"; }
  const world::GridGeometry& geometry() const override { return grid_.geometry(); }

 private:
  const StateGrid& grid_;
};

/// DenseRayCaster with empty-space skipping over a distance field: per voxel the chessboard
/// distance (in voxels, capped at 255) to the nearest voxel that could stop a ray, built once from
/// the grid (a two-pass chamfer, exact for this metric). Where that distance D is at least 3, the
/// ray jumps (D - 1) voxel edges along itself from where it leaves the current voxel (every voxel
/// it passes on the way lies within D - 1 voxels of the current one, hence is free) and resumes the
/// traversal in the voxel it lands in, with castRay's tMax expressions for that voxel; elsewhere it
/// steps voxel by voxel as DenseRayCaster. Same setup, borders, tie rule, range and bounds tests as
/// DenseRayCaster (the end of each ray runs its exact slow loop), so the hits are the same except
/// where the recomputed tMax and the walk's repeated additions round differently across an exact
/// tie (rays from voxel centres along rational diagonals): on the benchmark's rays it agrees with
/// castRay at >= 99.5 % (measured: every ray). The field is derived from the grid at construction:
/// call refresh() after changing the grid. Thread-safe (const).
/// Measured (bench `raycast`, keys raycast.ratio_skip beside raycast.ratio, loaded 2-core
/// machine): 0.5-0.9x the dense caster's speed on the factory (ratio 8.3-9.4 against the dense
/// caster's 16.3-17.4 in two runs, 8.6 vs 9.3 in a third; block-OR skipping at 8^3: 4.4 vs 9.5):
/// the jumps and the branchy walk between them cost more than the SSE rounds they replace. The
/// dense caster stays the hot path; this one is kept as the measured alternative.
class SkipRayCaster final : public RayCaster {
 public:
  explicit SkipRayCaster(const StateGrid& grid);
  /// Rebuilds the distance fields from the grid (after the grid changed).
  void refresh();
  RayHit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
              const CastQuery& query) const override;
  void castMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& directions,
                const CastQuery& query, std::vector<RayHit>& out) const override;
  std::string name() const override { return "skip-dda"; }
  const world::GridGeometry& geometry() const override { return grid_.geometry(); }
  /// Chessboard distance in voxels (0: the voxel itself stops rays; 255: 255 or more) to the
  /// nearest occupied voxel, or (stop_at_unknown) occupied or unknown one; x fastest.
  const std::vector<std::uint8_t>& distances(bool stop_at_unknown) const {
    return stop_at_unknown && has_unknown_ ? dist_unknown_ : dist_;
  }

 private:
  const StateGrid& grid_;
  bool has_unknown_ = false;
  std::vector<std::uint8_t> dist_, dist_unknown_;
};

/// Many rays from one origin through a StateGrid, each with its own max range, with the per-origin
/// setup of DenseRayCaster::cast done once (the exact voxel-to-SP visibility casts about 10^6 rays
/// per scanning-position candidate). cast(d, r) returns exactly DenseRayCaster::cast(origin, d,
/// {max_range_m = r}). Keeps a reference to the grid. Thread-safe (const).
class DenseRayFan {
 public:
  DenseRayFan(const StateGrid& grid, const Eigen::Vector3d& origin);
  ~DenseRayFan();
  DenseRayFan(const DenseRayFan&) = delete;
  DenseRayFan& operator=(const DenseRayFan&) = delete;
  RayHit cast(const Eigen::Vector3d& direction, double max_range_m) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// OctoMap's OcTree::castRay (the baseline). Voxel indices are reported in `geometry`, which must
/// be aligned with the tree (origin a multiple of the tree's resolution, same resolution).
class OctomapRayCaster final : public RayCaster {
 public:
  OctomapRayCaster(const octomap::OcTree& tree, const world::GridGeometry& geometry);
  RayHit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
              const CastQuery& query) const override;
  std::string name() const override { return "octomap-castRay"; }
  const world::GridGeometry& geometry() const override { return geom_; }

 private:
  const octomap::OcTree& tree_;
  world::GridGeometry geom_;
};

namespace detail {
/// Test hook: the most rays DenseRayCaster::castMany runs side by side (1: one at a time, 2: SSE2
/// pairs, 4 and 8: AVX2 and AVX-512 lanes where the CPU has them; default 8, the widest the CPU
/// runs). The results do not depend on it. Returns the previous value.
int setCastManyLanes(int lanes);
}  // namespace detail

/// Builds an OcTree holding `grid`'s occupied and free voxels (unknown ones absent).
std::unique_ptr<octomap::OcTree> toOctree(const StateGrid& grid);

}  // namespace ess::raycast
