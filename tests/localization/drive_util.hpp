#pragma once
// Shared set-up of the localization tests: worlds loaded as the other tests do, marker maps read
// with the renderer's reader, the localizer configured with the simulated Husky's mounts.
#include "ess/io/world_io.hpp"
#include "ess/localization/localizer.hpp"
#include "ess/render/markers.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/slamdrive/drive.hpp"
#include "ess/world/scene.hpp"

#include <memory>
#include <string>

namespace ess::test {

struct LoadedWorld {
  world::Scene scene;
  std::unique_ptr<sim::MeshScene> mesh;
};

inline LoadedWorld loadDataset(const std::string& name) {
  const auto w = io::loadWorld(std::string(ESS_SOURCE_DIR) + "/datasets/worlds/" + name);
  LoadedWorld l{world::buildScene(w.hall, w.layout, w.templates, w.layout_path), nullptr};
  l.mesh = std::make_unique<sim::MeshScene>(sim::MeshScene::fromScene(l.scene));
  return l;
}

inline std::vector<localization::MapMarker> markerMap(const std::string& name) {
  std::vector<localization::MapMarker> out;
  for (const auto& m : render::readMarkers(std::string(ESS_SOURCE_DIR) + "/params/markers/" + name + ".ini"))
    out.push_back({m.id, m.size_m, m.pose});
  return out;
}

inline localization::LocalizerConfig localizerConfig() {
  localization::LocalizerConfig c;
  world::RobotConfig robot;  // the committed [robot] defaults: LiDAR 1 m above the base centre
  localization::setMounts(c, robot);
  c.base_T_camera = slamdrive::defaultCameraMount();
  return c;
}

}  // namespace ess::test
