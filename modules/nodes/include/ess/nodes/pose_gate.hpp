#pragma once
// Where the base can be: a GROUND_TRUTH_POSE (or any pose from the bus) outside the hall is not
// used. Any host on the LAN can publish one; a scan or a LiDAR sweep from outside the hall would
// "succeed" with nothing in it.

#include "ess/nodes/bus.hpp"
#include "ess/world/hall.hpp"

#include <Eigen/Geometry>
#include <optional>
#include <string>

namespace ess::nodes {

/// The hall's interior as a box: x, y as the walls, z from 0.5 m below the floor to the roof.
Eigen::AlignedBox3d hallWorkspace(const world::HallConfig& hall);

class PoseGate {
 public:
  /// `workspace`: where a pose may be (unset: anywhere finite).
  explicit PoseGate(std::optional<Eigen::AlignedBox3d> workspace = std::nullopt) : box_(std::move(workspace)) {}
  /// True when `pose` is finite and inside (within 1 cm); else it is counted and logged (the first
  /// of a burst) as coming from `channel`.
  bool accept(const std::string& process, const std::string& channel, const Eigen::Isometry3d& pose);
  std::size_t rejected() const { return rejected_.total(); }

 private:
  std::optional<Eigen::AlignedBox3d> box_;
  Burst rejected_;
};

}  // namespace ess::nodes
