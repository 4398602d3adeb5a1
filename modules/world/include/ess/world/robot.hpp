#pragma once
// The robot as every tool sees it: one [robot] section (footprint, sensor mounts) read by the
// planner, the offline program, the simulated Husky, the Leica trigger, the renderer and the
// check, so that each quantity has one value.

#include "ess/common/params.hpp"

namespace ess::world {

struct RobotConfig {
  /// m: the footprint's radius (Husky 0.99 x 0.67 m: half-diagonal 0.6); the planners keep it
  /// free, the simulated base collides with it.
  double footprint_radius_m = 0.6;
  double footprint_length_m = 0.99;  ///< m, along the base's x (Husky)
  double footprint_width_m = 0.67;   ///< m, along the base's y (Husky)
  double terrestrial_height_m = 1.0; ///< m, terrestrial scanner origin above the floor (Tab. 4.6)
  double terrestrial_x_m = 0.0;      ///< m, its offset ahead of the base centre
  double terrestrial_y_m = 0.0;      ///< m, its offset to the base's left
  double lidar_height_m = 1.0;       ///< m, LiDAR origin above the floor (the thesis's simulation: both at 1 m)
  double lidar_x_m = 0.0;            ///< m, LiDAR offset ahead of the base centre
  double lidar_y_m = 0.0;            ///< m, LiDAR offset to the base's left
};

/// Declares [robot].
void declare(params::Schema& s, RobotConfig& r);

}  // namespace ess::world
