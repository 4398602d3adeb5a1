#include "ess/world/robot.hpp"

#include <algorithm>
#include <stdexcept>

namespace ess::world {

void declare(params::Schema& s, RobotConfig& r) {
  s.section("robot", "The robot: footprint and sensor mounts, one value for every tool (planner, offline "
                     "program, simulated Husky, Leica trigger, renderer, check).");
  s.number("footprint_radius_m", r.footprint_radius_m, "m", params::positive(),
           "footprint radius (Husky 0.99 x 0.67 m: half-diagonal 0.6); planners keep it free, the simulated base "
           "collides with it");
  s.number("footprint_length_m", r.footprint_length_m, "m", params::positive(), "footprint along the base's x");
  s.number("footprint_width_m", r.footprint_width_m, "m", params::positive(), "footprint along the base's y");
  s.number("terrestrial_height_m", r.terrestrial_height_m, "m", params::positive(),
           "terrestrial scanner origin above the floor (Tab. 4.6)");
  s.number("terrestrial_x_m", r.terrestrial_x_m, "m", params::any(), "terrestrial scanner ahead of the base centre");
  s.number("terrestrial_y_m", r.terrestrial_y_m, "m", params::any(), "terrestrial scanner left of the base centre");
  s.number("lidar_height_m", r.lidar_height_m, "m", params::positive(),
           "LiDAR origin above the floor (the thesis's simulation: both scanners at 1 m)");
  s.number("lidar_x_m", r.lidar_x_m, "m", params::any(), "LiDAR ahead of the base centre");
  s.number("lidar_y_m", r.lidar_y_m, "m", params::any(), "LiDAR left of the base centre");
  s.check([&r] {
    if (r.footprint_radius_m * 2 < std::max(r.footprint_length_m, r.footprint_width_m) * 0.5)
      throw std::invalid_argument("footprint_radius_m is far below the footprint's size");
  });
}

}  // namespace ess::world
