#pragma once
// The building shell (floor, walls, roof, pillars): part of the world but not an object.

#include "ess/world/mesh.hpp"

#include <Eigen/Core>
#include <vector>

namespace ess::world {

struct HallConfig {
  double x_min_m = -25.0;  ///< interior extent of the hall
  double x_max_m = 25.0;
  double y_min_m = -17.0;
  double y_max_m = 17.0;
  double height_m = 10.0;  ///< roof height
  double pillar_size_m = 0.5;                        ///< square pillar edge
  std::vector<Eigen::Vector2d> pillars;              ///< pillar centres, m
  Eigen::Vector2d start_xy{Eigen::Vector2d::Zero()};  ///< robot start position, m

  /// Throws std::invalid_argument on an empty hall, a non-positive height or a pillar outside.
  void checkValid() const;
  bool inside(const Eigen::Vector2d& p, double margin_m = 0.0) const {
    return p.x() >= x_min_m + margin_m && p.x() <= x_max_m - margin_m &&
           p.y() >= y_min_m + margin_m && p.y() <= y_max_m - margin_m;
  }
};

/// Floor (z = 0), roof (z = height), four walls (planes at the interior extent) and the pillars.
Mesh buildHallShell(const HallConfig& hall);

}  // namespace ess::world
