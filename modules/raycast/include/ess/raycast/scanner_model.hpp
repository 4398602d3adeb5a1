#pragma once
// Scanner models and their ray direction sets (eq. 3.3-3.5 of the thesis), precomputed once.

#include "ess/common/params.hpp"

#include <Eigen/Core>
#include <string>
#include <vector>

namespace ess::raycast {

struct ScannerModel {
  std::string name = "terrestrial";
  double h_fov_deg = 360.0;     ///< horizontal field of view, deg
  double v_fov_deg = 300.0;     ///< vertical field of view, deg (> 180: from the zenith down, e.g. BLK360 300)
  double h_res_deg = 0.1;       ///< horizontal angular step, deg
  double v_res_deg = 0.1;       ///< vertical angular step, deg
  double min_range_m = 0.6;     ///< nearer returns are not measured
  double max_range_m = 60.0;    ///< farther returns are not measured
  double sensor_height_m = 1.0; ///< above the floor, m

  /// Throws std::invalid_argument naming the bad field (non-positive resolution, min >= max range,
  /// a field of view out of (0, 360]).
  void checkValid() const;
  /// Polar angle range (phi from +z, eq. 3.5) covered by the vertical field of view, deg:
  /// v_fov <= 180: [90 - v/2, 90 + v/2]; v_fov > 180: [0, v/2].
  std::pair<double, double> polarRangeDeg() const;

  /// Leica BLK360-like terrestrial scanner: 0.6-60 m, 360 x 300 deg.
  static ScannerModel terrestrial(double res_deg = 0.1, double height_m = 1.0);
  /// Ouster OS0-like LiDAR: 0.3-50 m, 360 x 90 deg.
  static ScannerModel lidar(double h_res_deg = 0.2, double v_res_deg = 0.7, double height_m = 1.0);
};

/// Declares a scanner's optics in the schema's current section ([scanner.terrestrial] or
/// [scanner.lidar]): fields of view, angular resolutions, range limits. The height comes from
/// the robot's mounts ([robot]), not from here.
void declare(params::Schema& s, ScannerModel& m);

/// Unit directions: theta in [-h_fov/2, h_fov/2) by h_res (the whole circle when h_fov = 360),
/// phi over polarRangeDeg() by v_res, both ends included; x = sin(phi) cos(theta),
/// y = sin(phi) sin(theta), z = cos(phi). Rows of constant phi, theta fastest.
std::vector<Eigen::Vector3f> directionSet(const ScannerModel& model);

/// A 1-degree sphere (360 x 181 directions, phi 0..180 deg) as used for gains and benchmarks.
std::vector<Eigen::Vector3f> unitSphere(double res_deg = 1.0);

}  // namespace ess::raycast
