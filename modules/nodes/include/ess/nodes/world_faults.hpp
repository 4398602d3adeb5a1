#pragma once
// The faults of the simulated world (issue #16 item 3, [faults] block and move_marker), as the
// renderer applies them: the hall the sensors see changes, the twin and the marker map do not.

#include "ess/common/log.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/world/scene.hpp"

#include <memory>
#include <string>
#include <vector>

namespace ess::nodes {

/// The renderer's Embree LiDAR in a hall where obstacles appear (the fault "block"): at each
/// advance() the obstacles whose simulated time has come are added to the hall (a box on the
/// floor, the shell's label) and the ray-tracing scene is rebuilt; each is reported once to the
/// bus's fault injector (faults.json's events). Without obstacles it is the plain Embree LiDAR.
class BlockedHallLidar : public sensors::LidarSource {
 public:
  BlockedHallLidar(const world::Scene& scene, sim::ScanSpec spec, bool noise, std::uint64_t seed, Bus& bus);
  /// Places the obstacles due at simulated `utime`.
  void advance(std::int64_t utime);
  int rows() const override { return lidar_->rows(); }
  int cols() const override { return lidar_->cols(); }
  void render(const Eigen::Isometry3d& sensor_pose_world, sensors::RangeImage& out) override { lidar_->render(sensor_pose_world, out); }
  std::size_t obstaclesPlaced() const;
  const sim::MeshScene& mesh() const { return *mesh_; }

 private:
  void rebuild();
  world::Scene scene_;
  sim::ScanSpec spec_;
  bool noise_;
  std::uint64_t seed_;
  Bus& bus_;
  std::vector<FaultConfig::Obstacle> obstacles_;
  std::vector<bool> placed_;
  std::unique_ptr<sim::MeshScene> mesh_;
  std::unique_ptr<sensors::EmbreeLidar> lidar_;
};

/// The fault "move_marker" on the markers the renderer draws (any type with `id`, `name` and
/// `pose`, render::Marker): each listed marker displaced by its (dx, dy), reported to the bus's
/// fault injector and logged; `source` names the marker file.
template <class MarkerT>
void moveMarkers(std::vector<MarkerT>& markers, Bus& bus, const std::string& source) {
  if (!bus.faults()) return;
  for (const auto& mv : bus.faults()->config().markerMoves()) {
    bool found = false;
    for (auto& m : markers)
      if (m.id == mv.id) {
        found = true;
        m.pose.translation() += Eigen::Vector3d(mv.dx_m, mv.dy_m, 0);
        const std::string d = ess::log::cat("marker ", m.id, " (", m.name, ") drawn (", mv.dx_m, ", ", mv.dy_m, ") m from its place in ", source);
        bus.faults()->worldEvent("marker", 0, d);
        ess::log::warn(bus.process(), ": fault move_marker: ", d);
      }
    if (!found) ess::log::error(bus.process(), ": fault move_marker: no marker ", mv.id, " in ", source, ": nothing moved");
  }
}

}  // namespace ess::nodes
