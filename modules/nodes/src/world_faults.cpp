#include "ess/nodes/world_faults.hpp"

#include "ess/common/log.hpp"
#include "ess/world/primitives.hpp"

#include <algorithm>
#include <cstdio>

namespace ess::nodes {

BlockedHallLidar::BlockedHallLidar(const world::Scene& scene, sim::ScanSpec spec, bool noise, std::uint64_t seed, Bus& bus)
    : scene_(scene), spec_(std::move(spec)), noise_(noise), seed_(seed), bus_(bus) {
  if (bus_.faults()) obstacles_ = bus_.faults()->config().obstacles();
  placed_.assign(obstacles_.size(), false);
  rebuild();
}

void BlockedHallLidar::rebuild() {
  lidar_.reset();
  mesh_ = std::make_unique<sim::MeshScene>(sim::MeshScene::fromScene(scene_));
  lidar_ = std::make_unique<sensors::EmbreeLidar>(*mesh_, spec_, noise_, seed_);
}

void BlockedHallLidar::advance(std::int64_t utime) {
  const double t = static_cast<double>(utime) * 1e-6;
  bool changed = false;
  for (std::size_t k = 0; k < obstacles_.size(); ++k) {
    const auto& o = obstacles_[k];
    if (placed_[k] || t < o.start_s) continue;
    placed_[k] = true;
    changed = true;
    scene_.shell.append(world::prim::box(Eigen::Vector3d(o.size_m, o.size_m, o.height_m), Eigen::Vector3d(o.x_m, o.y_m, 0.5 * o.height_m)));
    char d[160];
    std::snprintf(d, sizeof d, "obstacle %zu (fault block): %.2f m box at (%.2f, %.2f) in the LiDAR's hall", k + 1, o.size_m, o.x_m, o.y_m);
    if (bus_.faults()) bus_.faults()->worldEvent("obstacle", t, d);
    ess::log::warn(bus_.process(), ": ", d, " at simulated ", t, " s");
  }
  if (changed) rebuild();
}

std::size_t BlockedHallLidar::obstaclesPlaced() const { return static_cast<std::size_t>(std::count(placed_.begin(), placed_.end(), true)); }

}  // namespace ess::nodes
