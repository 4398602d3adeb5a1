#pragma once
// Missing and unexpected equipment (issue #17; thesis Sec. 5.2: "the prior model for this
// environment does not correspond to the current state"). Both use measured data and the scans'
// poses only, never the truth:
//  - ray evidence: every ray_stride-th point of a scan is a ray from the scan's position; where it
//    passes through a prior object's surface and returns well beyond it, the scanner saw through
//    where that object should stand;
//  - the hall-wide occupancy (voxels of every scan point off the floor and the shell), clustered
//    where no object's surface (at its estimated pose) explains it.

#include "ess/check/check.hpp"
#include "ess/world/footprint.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace ess::check {

/// Rays that reached an object's prior surface: passed through it (returned beyond) or ended on it.
struct RayCounts {
  std::size_t through = 0, hit = 0;
};

/// Casts scan rays through the prior objects' meshes (Embree, ess::sim::MeshScene).
class RayEvidence {
 public:
  RayEvidence(const world::Scene& prior, const CheckConfig& config);
  ~RayEvidence();
  RayEvidence(const RayEvidence&) = delete;
  RayEvidence& operator=(const RayEvidence&) = delete;
  /// One scan: the sensor's position (from the scan's pose) and points of it (world frame), each
  /// the end of one ray. Call from one thread at a time (it uses config.num_threads itself).
  void addScan(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& points);
  const std::vector<RayCounts>& counts() const;  ///< per prior object, scene order
  std::size_t rays() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sets rays_through / rays_hit on every result and turns an object that is not judged
/// (NotEnoughData) into Missing when at least missing_min_rays rays passed through its prior surface
/// and they are at least missing_through_fraction of the rays that reached it (the reason says so).
/// An object judged Ok whose prior place is seen through that way keeps its fit only when the fit
/// is strong (relocated_min_fitness, relocated_min_seen_fraction); a weak fit elsewhere is the
/// template fitted to other geometry, and the object is Missing too.
void applyRayEvidence(std::vector<ObjectResult>& results, const std::vector<RayCounts>& counts, const CheckConfig& config);

/// Voxel occupancy of the whole hall (every scan point off the floor, the walls, the pillars and
/// the roof), for equipment the prior does not know.
class HallOccupancy {
 public:
  HallOccupancy(const world::HallConfig& hall, const CheckConfig& config);
  ~HallOccupancy();
  HallOccupancy(const HallOccupancy&) = delete;
  HallOccupancy& operator=(const HallOccupancy&) = delete;
  /// True when a point is off the floor and the shell (thread-safe).
  bool keeps(const Eigen::Vector3f& p) const;
  /// Adds points that passed keeps().
  void add(const std::vector<Eigen::Vector3f>& points);
  struct Voxel {
    Eigen::Vector3f centroid;
    std::uint32_t points = 0;
  };
  std::vector<Voxel> voxels() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A cluster of unexplained occupancy: equipment the prior does not know.
struct UnexpectedCluster {
  int id = 0;                              ///< 1-based, by decreasing point count
  Eigen::Vector2d centre{Eigen::Vector2d::Zero()};  ///< of the footprint rectangle, world x-y
  double size_x_m = 0, size_y_m = 0;       ///< the minimum-area rectangle's sides (x: along yaw)
  double yaw_rad = 0;                      ///< of the rectangle's x side, in (-pi/2, pi/2]
  double z_min_m = 0, z_max_m = 0;         ///< height range of its points
  std::size_t points = 0, voxels = 0;
  world::Polygon2 hull;                    ///< convex footprint outline
};

/// Clusters (26-connected voxels) of the occupancy farther than unexpected_distance_m from every
/// object's surface: a judged object's at its estimated pose, others at the prior pose, a missing
/// one not at all; the points within reach of an articulated object whose configuration differs
/// are its own. Clusters with at least unexpected_min_points points whose largest extent reaches
/// unexpected_min_size_m, by decreasing size.
std::vector<UnexpectedCluster> findUnexpected(const world::Scene& prior, const std::vector<ObjectResult>& results,
                                              const HallOccupancy& occupancy, const CheckConfig& config);

/// The minimum-area rectangle around points (x-y): centre, sides, yaw in (-pi/2, pi/2].
void minAreaRectangle(const world::Polygon2& hull, Eigen::Vector2d& centre, double& size_x, double& size_y, double& yaw);

}  // namespace ess::check
