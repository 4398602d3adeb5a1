#pragma once
// Scanner simulation (thesis Sec. 2.2-2.3): the terrestrial scanner (Leica BLK360-like) and the
// LiDAR (Ouster OS0-like) traced exactly against the world's mesh, with seeded range noise.

#include "ess/raycast/scanner_model.hpp"
#include "ess/sim/mesh_scene.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::sim {

/// Range noise: a zero-mean normal along the beam whose sigma is linear in the true range through
/// (near_range_m, near_sigma_m) and (far_range_m, far_sigma_m), clamped to [min_sigma_m, max_sigma_m].
struct RangeNoise {
  double near_range_m = 0.0, near_sigma_m = 0.0;
  double far_range_m = 1.0, far_sigma_m = 0.0;
  double min_sigma_m = 0.0;
  double max_sigma_m = 0.0;  ///< <= 0: no upper clamp

  /// Sigma at `range_m`, metres.
  double sigmaM(double range_m) const;
  bool isZero() const { return near_sigma_m <= 0.0 && far_sigma_m <= 0.0 && min_sigma_m <= 0.0; }

  /// No noise.
  static RangeNoise none() { return RangeNoise{}; }
  /// Leica BLK360: 4 mm at 10 m, proportional to the range, at least 1 mm.
  static RangeNoise terrestrialBlk360();
  /// Ouster OS0: 1.5 cm up to 1 m, linear to 5 cm at 50 m (5 cm beyond).
  static RangeNoise lidarOs0();
};

/// What a real terrestrial scanner adds to the exact trace (issue #13 item 2, Sec. 2.2.2, the
/// BLK360 datasheet), each off at its neutral value. Seeded with the scan's seed.
struct ScanEffects {
  /// Beam-pointing error, deg (one normal per axis across the beam): the beam goes off its nominal
  /// direction and the point is reported along the nominal one at the range it measured.
  double angular_sigma_deg = 0.0;
  /// Returns whose incidence angle (beam to surface normal) exceeds this are lost, deg (90: none).
  double max_incidence_deg = 90.0;
  /// Reflectivity (0..1) of the hall shell, of the objects, and of the objects in dark_objects.
  double reflectivity_shell = 0.6, reflectivity_objects = 0.5, dark_reflectivity = 0.05;
  std::vector<std::int32_t> dark_objects;  ///< object ids (labels) with dark_reflectivity
  /// A return is lost when reflectivity * cos(incidence) * min(1, (10 m / range)^2) < min_signal (0: never).
  double min_signal = 0.0;
  /// Mixed pixels: where two returns next to each other in a row differ by more than
  /// mixed_pixel_min_jump_m, the farther one is, with this probability, placed at a uniform
  /// random range between the two (the footprint straddles the depth edge).
  double mixed_pixel_probability = 0.0;
  double mixed_pixel_min_jump_m = 0.05;

  double reflectivityOf(std::int32_t label) const;
  bool any() const {
    return angular_sigma_deg > 0 || max_incidence_deg < 90 || min_signal > 0 || mixed_pixel_probability > 0;
  }
  static ScanEffects none() { return ScanEffects{}; }
  /// The defaults of [scanner.terrestrial]: 0.018 deg pointing (the datasheet's 6 mm 3D accuracy
  /// at 10 m beside its 4 mm range accuracy), 85 deg incidence, min_signal 0.01, mixed pixels 0.3
  /// beyond a 5 cm jump, no dark object.
  static ScanEffects terrestrialBlk360();
};

/// A scanner: its direction pattern and range limits (ScannerModel), its range noise and the
/// other effects of a real scanner.
struct ScanSpec {
  raycast::ScannerModel model;
  RangeNoise noise;
  ScanEffects effects;
  /// A polished floor (thesis Sec. 5.2): this fraction of the rays that hit the floor (z = 0)
  /// goes on mirrored and returns the total path, a point "under the ground level". Only the
  /// LiDAR renderers (sensors::EmbreeLidar) use it; seeded by their seed. 0: a matt floor.
  double floor_mirror_fraction = 0.0;

  /// Terrestrial scanner: 0.6-60 m, 360 x 300 deg at `res_deg` both ways, BLK360 range noise and
  /// no other effect (the tools take [scanner.terrestrial]'s, ScanEffects::terrestrialBlk360 by default). The
  /// 300-deg vertical field of a scanner turning 360 deg covers each direction once as phi
  /// 0..150 deg from the zenith (raycast::directionSet): 3600 x 1501 = 5.4 M rays at 0.1 deg.
  static ScanSpec terrestrial(double res_deg = 0.1, double height_m = 1.0);
  /// LiDAR: 0.3-50 m, 360 x 90 deg, OS0 noise.
  static ScanSpec lidar(double h_res_deg = 0.2, double v_res_deg = 0.7, double height_m = 1.0);
  /// Ouster OS0-128 pattern: 2048 columns x 128 rows over 90 deg (rows at 90/127 deg, ends
  /// included), 0.3-50 m, OS0 noise. 262 144 rays.
  static ScanSpec os0_128(double height_m = 1.0);

  /// Sensor pose over the floor point (x, y) (floor at z = 0): z = model.sensor_height_m,
  /// rotated by `yaw_rad` about +z.
  Eigen::Isometry3d sensorPose(double x_m, double y_m, double yaw_rad = 0.0) const;
};

/// One "Ang comb" column of thesis Tab. 4.4 (angular resolutions hor./ver. of both scanners).
struct AngComb {
  int index = 0;
  ScanSpec terrestrial;  ///< uses ScannerModel h_res/v_res as in the table
  ScanSpec lidar;
};
/// Tab. 4.4: comb 0 = terrestrial 0.1/0.1 deg + LiDAR 0.2/0.7 deg; comb 1 = 0.1/0.1 + 1/1;
/// comb 2 = 0.2/0.7 + 1/1. Throws std::invalid_argument for another index.
AngComb angComb(int index, double sensor_height_m = 1.0);

/// A simulated scan: one point per ray whose first surface lies within the model's range limits
/// (and that the effects did not lose).
struct SimulatedScan {
  Eigen::Isometry3d sensor_pose_world{Eigen::Isometry3d::Identity()};
  std::vector<Eigen::Vector3f> points_sensor; ///< nominal direction * measured range, sensor frame
  std::vector<Eigen::Vector3f> points_world;  ///< (sensor_pose_world * points_sensor[k]) in float
  std::vector<std::int32_t> labels;           ///< label of the face hit (object id; -1 shell)
  std::vector<std::uint8_t> intensity;        ///< 255 * reflectivity * cos(incidence), clamped
  std::vector<std::uint32_t> ray_index;       ///< index of the ray in the direction set
  std::size_t num_rays = 0;                   ///< rays traced (the direction set's size)

  std::size_t size() const { return points_world.size(); }
};

/// A scan as an organised grid over its direction set (rows = polar angle, columns = azimuth,
/// column fastest: raycast::directionSet's order): per cell the sensor-frame point (NaN: no
/// return), the intensity and the label (-2: no return). `cols` is the direction set's azimuth
/// count for `model`; throws std::invalid_argument when num_rays is not rows x cols.
struct ScanGrid {
  std::size_t rows = 0, cols = 0;
  /// The angular layout (raycast::directionSet): row r at polar angle polar0 + r * polar_step
  /// from the zenith, column c at azimuth azimuth0 + c * azimuth_step, degrees.
  double azimuth0_deg = 0.0, azimuth_step_deg = 0.0, polar0_deg = 0.0, polar_step_deg = 0.0;
  std::vector<Eigen::Vector3f> points_sensor;
  std::vector<std::uint8_t> intensity;
  std::vector<std::int32_t> labels;
};
ScanGrid toGrid(const SimulatedScan& scan, const raycast::ScannerModel& model);
/// Azimuth columns of the model's direction set (raycast::directionSet).
std::size_t gridColumns(const raycast::ScannerModel& model);

/// Simulates one scan from `sensor_pose_world` (sensor -> world; the directions of
/// raycast::directionSet(spec.model) are in the sensor frame: +z up, theta about z). Each ray
/// measures the first surface along it (a surface nearer than min_range_m occludes and gives no
/// point); a point is kept when its true range is within [min_range_m, max_range_m] and is placed
/// at the true range plus noise drawn from ess::Rng(seed) (Rng::normalZiggurat), one normal per
/// kept point in ray order, so the same seed gives the same scan on every platform. spec.effects
/// (pointing error, grazing and dark-surface losses, mixed pixels) draw from their own streams of
/// the same seed.
/// Single-threaded.
SimulatedScan simulateScan(const MeshScene& scene, const ScanSpec& spec, const Eigen::Isometry3d& sensor_pose_world,
                           std::uint64_t seed);
/// The same with a precomputed direction set (sensor frame; e.g. directionSet(spec.model) kept
/// across the scans of a LiDAR renderer). ray_index indexes `directions_sensor`.
SimulatedScan simulateScan(const MeshScene& scene, const ScanSpec& spec,
                           const std::vector<Eigen::Vector3f>& directions_sensor,
                           const Eigen::Isometry3d& sensor_pose_world, std::uint64_t seed);
/// The same into `out` (cleared first), keeping its buffers' capacity: a renderer that simulates
/// scan after scan allocates (and page-faults) nothing once warm.
void simulateScan(const MeshScene& scene, const ScanSpec& spec, const std::vector<Eigen::Vector3f>& directions_sensor,
                  const Eigen::Isometry3d& sensor_pose_world, std::uint64_t seed, SimulatedScan& out);

}  // namespace ess::sim
