#include "slam_drive.hpp"

#include "ess/pipeline/pk_plan.hpp"
#include "ess/render/markers.hpp"

#include <cmath>

namespace ess::bench {

std::vector<Eigen::Vector2d> factoryDrivePath(const std::string& source_dir, double max_length_m) {
  const auto params = pipeline::readPlanParams(source_dir + "/params/ess.ini");
  const auto prior = pipeline::loadPrior(source_dir + "/datasets/worlds/factory", params.resolution_m);
  pk::PkConfig cfg = params.pk;
  cfg.start_xy = prior.start_xy;
  const auto r = pk::runPkPhase(*prior.grid, cfg);
  if (r.status != pk::PkStatus::Ok) throw std::runtime_error("factory drive: the PK plan failed: " + r.message);
  const auto& g = r.projection;
  std::vector<Eigen::Vector2d> pts;
  for (const auto& seg : r.path_cells)
    for (const auto& c : seg) {
      const Eigen::Vector2d p = g.origin + (c.cast<double>() + Eigen::Vector2d(0.5, 0.5)) * g.resolution;
      if (pts.empty() || (p - pts.back()).norm() > 1e-6) pts.push_back(p);
    }
  // About 1 m between waypoints (the grid's 8-connected steps would make the base turn at every cell).
  std::vector<Eigen::Vector2d> out;
  double length = 0;
  for (const auto& p : pts) {
    if (!out.empty() && (p - out.back()).norm() < 1.0 && &p != &pts.back()) continue;
    if (!out.empty()) length += (p - out.back()).norm();
    out.push_back(p);
    if (max_length_m > 0 && length >= max_length_m) break;
  }
  return out;
}

std::vector<Eigen::Vector2d> corridorDrivePath() { return {{-26.0, 0.3}, {26.0, 0.3}}; }

std::vector<localization::MapMarker> markerMap(const std::string& source_dir, const std::string& world) {
  std::vector<localization::MapMarker> out;
  for (const auto& m : render::readMarkers(source_dir + "/params/markers/" + world + ".ini"))
    out.push_back({m.id, m.size_m, m.pose});
  return out;
}

}  // namespace ess::bench
