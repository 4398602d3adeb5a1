#pragma once
// The installation check (thesis Sec. 3.6.2, 4.1.3, 4.3): how densely the measured cloud covers
// the prior model, where each object really stands (ICP against its prior surface), and which
// objects are shifted. Input: points in the world frame only; labels of simulated scans are truth,
// and a real scanner has none, so the check never sees them.

#include "ess/check/config.hpp"
#include "ess/common/progress.hpp"
#include "ess/world/scene.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ess::check {

// ---------------------------------------------------------------------------------------------
// Measured cloud

/// The merged measured cloud: centroids of `voxel_m` voxels, restricted to where objects may be
/// (prior boxes + crop margin), without floor and hall shell; indexed by an x-y grid for crops.
class MeasuredCloud {
 public:
  MeasuredCloud() = default;
  MeasuredCloud(std::vector<Eigen::Vector3f> points, double cell_m);
  const std::vector<Eigen::Vector3f>& points() const { return points_; }
  std::size_t size() const { return points_.size(); }
  /// Indices of the points inside the box [lo, hi].
  std::vector<std::uint32_t> crop(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) const;

 private:
  std::vector<Eigen::Vector3f> points_;  // sorted by grid cell
  Eigen::Vector2f origin_{0, 0};
  float cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> cell_start_;  // nx*ny + 1
};

/// Accumulates scans (world-frame points) into the voxel centroids of a MeasuredCloud. Feed it
/// scan after scan so that the raw scans never need to be held together.
class MeasuredCloudBuilder {
 public:
  MeasuredCloudBuilder(const world::Scene& prior, const CheckConfig& config);
  ~MeasuredCloudBuilder();
  MeasuredCloudBuilder(const MeasuredCloudBuilder&) = delete;
  MeasuredCloudBuilder& operator=(const MeasuredCloudBuilder&) = delete;

  void add(const std::vector<Eigen::Vector3f>& points_world);
  /// True when a point can matter to an object (inside the region of interest, off the floor, the
  /// walls and the pillars). Thread-safe: readers may filter in parallel before addKept().
  bool keeps(const Eigen::Vector3f& p) const;
  /// Adds points that passed keeps(); `received` counts the points they were selected from.
  void addKept(const std::vector<Eigen::Vector3f>& kept, std::size_t received);
  /// The cloud of everything added so far (the builder stays usable: add more, build again).
  MeasuredCloud build() const;
  std::size_t pointsReceived() const { return received_; }
  std::size_t pointsKept() const { return kept_; }
  std::size_t voxels() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t received_ = 0, kept_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Density (Fig. 3.10, 4.17)

struct DistanceStats {
  std::size_t points = 0;       ///< reference points
  double mean_m = 0, median_m = 0, p90_m = 0;  ///< of the capped distances
  double within_1cm = 0;        ///< fraction of reference points with a measured point within 1 cm
  double unseen = 0;            ///< fraction at or above density_max_m
};

struct DensityResult {
  DistanceStats overall;
  std::vector<DistanceStats> per_object;  ///< scene order
  /// Top-view heat map: mean capped distance of the reference points per x-y cell (-1: none).
  Eigen::Vector2d map_origin{Eigen::Vector2d::Zero()};
  double map_cell_m = 0.25;
  int map_width = 0, map_height = 0;
  std::vector<float> map_mean_m;  ///< row-major, j * width + i
  /// Histogram of the capped distances: bin k covers [k, k+1) * bin_m; the last bin holds >= cap.
  double histogram_bin_m = 0.002;
  std::vector<std::size_t> histogram;
};

/// For every point of each object's reference cloud (sampled at density_reference_density_per_m2
/// at its prior pose) the distance to the nearest measured point, capped at density_max_m.
DensityResult computeDensity(const world::Scene& prior, const MeasuredCloud& measured, const CheckConfig& config,
                             const ProgressFn& progress = {});

// ---------------------------------------------------------------------------------------------
// Per-object pose

enum class ObjectStatus {
  Ok,             ///< registered: the offsets are meaningful
  NotEnoughData,  ///< seen too little to judge (never reported as in place)
  Missing,        ///< the scanners saw through where its surface should be: it is not there
};
const char* toString(ObjectStatus s);

struct ObjectResult {
  int id = 0;
  std::string name, template_name, category;
  ObjectStatus status = ObjectStatus::NotEnoughData;
  std::string reason;              ///< why not enough data ("" when Ok)
  /// Estimated offsets of the object's origin and orientation (true pose - prior pose), m / rad.
  double dx_m = 0, dy_m = 0, dz_m = 0, droll_rad = 0, dpitch_rad = 0, dyaw_rad = 0;
  Eigen::Isometry3d motion{Eigen::Isometry3d::Identity()};  ///< world-frame motion: true = motion * prior
  double fitness = 0;              ///< inlier fraction of the object's measured points
  double rmse_m = 0;               ///< of the inliers' point-to-plane distances
  std::size_t crop_points = 0;     ///< measured points in the crop box
  std::size_t excluded_points = 0; ///< of those, claimed by a neighbour
  std::size_t inliers = 0;         ///< measured points within inlier_distance_m of the surface
  double seen_fraction = 0;        ///< fraction of the model's surface samples seen
  double xy_constraint = 0;        ///< smallest eigenvalue of sum(n_xy n_xy^T) over inliers
  bool coarse_search = false;      ///< the coarse (x, y, yaw) search ran
  int iterations = 0;              ///< ICP iterations of the chosen solution
  // Articulated templates (TemplateParts): the base decides; the rest is compared at its pose.
  bool articulated = false;        ///< judged by its base (the pose above is the base's)
  bool by_base = false;            ///< the base's registration gave the pose (else the whole template's)
  bool configuration_differs = false;  ///< the part above the base deviates from the template
  std::size_t upper_points = 0;    ///< measured points above the base compared with the template
  double deviating_fraction = 0;   ///< of those, farther than config_deviation_m from its surface
  // Ray evidence (missing equipment): scan rays through the prior surface.
  std::size_t rays_through = 0;    ///< rays whose measured return lies beyond its prior surface
  std::size_t rays_hit = 0;        ///< rays that ended on its prior surface
};

/// Registers every object of `prior` against the measured cloud. An articulated object (its
/// template's parts) is registered twice: its base alone (crop, model and ICP restricted to the
/// base's height band), which decides the pose when it is Ok, and the whole template (the pose
/// when the base is not judged); then the measured points above the base are compared with the
/// template at that pose (configuration_differs). Progress counts objects (both
/// passes). Results in scene order.
std::vector<ObjectResult> registerObjects(const world::Scene& prior, const MeasuredCloud& measured,
                                          const CheckConfig& config, const ProgressFn& progress = {});

// ---------------------------------------------------------------------------------------------
// Lower-level pieces, exposed for tests

/// Surface samples with the outward normal of their face, uniformly at `density_per_m2`.
struct SurfaceSamples {
  std::vector<Eigen::Vector3f> points, normals;
};
SurfaceSamples sampleWithNormals(const world::Mesh& mesh, double density_per_m2, std::uint64_t seed);
/// The samples of `mesh`'s outer surface: a sample is kept when, from a point 2 mm off its face on
/// either side, one ray leaves the mesh without hitting it: the normal first, then the directions
/// of a fixed 64-direction set that lie in that side's half-space. Face parts inside the solid (two touching parts' shared faces, a body's
/// face behind a door mounted on it) fail on both sides and are dropped. Independent of the
/// faces' winding. Order kept; deterministic.
SurfaceSamples exteriorSamples(const world::Mesh& mesh, const SurfaceSamples& samples);

/// Result of one rigid registration of `measured` points onto a model surface.
struct IcpResult {
  Eigen::Isometry3d measured_to_model{Eigen::Isometry3d::Identity()};
  double fitness = 0, rmse_m = 0, xy_constraint = 0;
  std::size_t inliers = 0;
  int iterations = 0;
};

/// A model surface (samples with normals) with a nearest-neighbour index.
class SurfaceModel {
 public:
  explicit SurfaceModel(SurfaceSamples samples);
  ~SurfaceModel();
  SurfaceModel(SurfaceModel&&) noexcept;
  SurfaceModel& operator=(SurfaceModel&&) noexcept;
  SurfaceModel(const SurfaceModel&) = delete;
  SurfaceModel& operator=(const SurfaceModel&) = delete;

  const SurfaceSamples& samples() const;
  /// Nearest sample to p: index, squared distance.
  std::pair<std::uint32_t, float> nearest(const Eigen::Vector3f& p) const;
  /// Nearest sample within sqrt(max_d2): (index, squared distance), or (0, max_d2) when none.
  std::pair<std::uint32_t, float> nearestWithin(const Eigen::Vector3f& p, float max_d2) const;
  /// Point-to-plane ICP of `points` (world) starting from `initial` (measured -> model), pairs
  /// within a distance schedule from config.icp_max_correspondence_m to icp_min_correspondence_m.
  IcpResult icp(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& initial,
                const CheckConfig& config) const;
  /// Fitness, inliers, rmse and x-y constraint of `points` under `measured_to_model`.
  IcpResult evaluate(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& measured_to_model,
                     const CheckConfig& config) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The input of an object's first ICP run in registerObjects, for comparisons with other ICP
/// implementations (ess-bench's PCL baseline): the object's ICP model (its reference cloud: surface
/// samples with normals at the prior pose) and its measured points as the first pass prepares them
/// (the crop box, thinned to the model spacing, points claimed by neighbours at their prior poses
/// removed, subsampled to icp_max_points). That run is SurfaceModel(model).icp(points, identity,
/// config); registerObjects may add a coarse search, a re-centred crop and a second pass.
struct IcpInput {
  std::size_t object = 0;               ///< index in prior.objects
  SurfaceSamples model;                 ///< world frame, prior pose
  std::vector<Eigen::Vector3f> points;  ///< measured, world frame
};
/// The inputs of `objects` (indices into prior.objects; std::out_of_range when one is not).
std::vector<IcpInput> firstIcpInputs(const world::Scene& prior, const MeasuredCloud& measured,
                                     const CheckConfig& config, const std::vector<std::size_t>& objects);

/// Offsets of a world-frame motion about the object's prior pose: (dx, dy, dz) = motion * o - o for
/// the prior origin o, (droll, dpitch, dyaw) from the rotation R = Rz Ry Rx of motion.
void offsetsFromMotion(const Eigen::Isometry3d& motion, const Eigen::Vector3d& prior_origin, ObjectResult& r);

}  // namespace ess::check
