#pragma once
// The GUI-less view of a simulated run: the hall's footprints, the SPs, the robot's trail and
// pose, drawn into a PNG (replaced atomically): ess-renderer's map-picture hook.

#include "ess/world/scene.hpp"

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace ess::nodes {

class MapPicture {
 public:
  /// `sps`: scanning positions to mark (e.g. from ess-plan's sps.csv), in order.
  MapPicture(const world::Scene& scene, std::vector<Eigen::Vector2d> sps, double px_per_m = 20.0);
  /// Appends the pose to the trail and writes `path` (temporary file + rename).
  void update(const std::string& path, double sim_time_s, const Eigen::Isometry3d& base_pose);

 private:
  const world::Scene& scene_;
  std::vector<Eigen::Vector2d> sps_, trail_;
  double ppm_;
};

/// The positions (x_m, y_m) of an sps.csv (ess-plan or ess-offline, io::readSpsCsv), in order;
/// throws ess::IoError/ParseError.
std::vector<Eigen::Vector2d> readSpsCsv(const std::string& path);

}  // namespace ess::nodes
