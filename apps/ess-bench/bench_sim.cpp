#include "bench_sim.hpp"

#include "ess/io/world_io.hpp"
#include "ess/raycast/ray_caster.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/raycast/state_grid.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/scene.hpp"
#include "ess/world/voxel_grid.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

struct Factory {
  io::WorldFiles files;
  world::Scene scene;
};

Factory loadFactory(const std::string& source_dir) {
  Factory f;
  f.files = io::loadWorld(source_dir + "/datasets/worlds/factory");
  f.scene = world::buildScene(f.files.hall, f.files.layout, f.files.templates, f.files.layout_path);
  return f;
}

// Free at height z: 72 horizontal rays find nothing nearer than `clearance_m`, the ray down meets
// the floor at z = 0 and the ray up the roof (not inside or under an object).
bool isFree(const sim::MeshScene& s, const world::HallConfig& hall, double x, double y, double z, double clearance_m) {
  const Eigen::Vector3d o(x, y, z);
  for (int k = 0; k < 72; ++k) {
    const double a = k * 5.0 * M_PI / 180.0;
    const auto h = s.intersect(o, Eigen::Vector3d(std::cos(a), std::sin(a), 0.0), 0.0, 1e3);
    if (!h.hit || h.range_m < clearance_m) return false;
  }
  const auto down = s.intersect(o, -Eigen::Vector3d::UnitZ(), 0.0, 1e3);
  const auto up = s.intersect(o, Eigen::Vector3d::UnitZ(), 0.0, 1e3);
  return down.hit && std::abs(down.point.z()) < 1e-6 && down.label == sim::kShellLabel && up.hit &&
         up.label == sim::kShellLabel && up.point.z() > hall.height_m - 0.5;
}

// The free point nearest the hall centre on a 0.25 m lattice (deterministic), at height z.
Eigen::Vector2d freePointNearCentre(const sim::MeshScene& s, const world::HallConfig& hall, double z) {
  const double cx = 0.5 * (hall.x_min_m + hall.x_max_m), cy = 0.5 * (hall.y_min_m + hall.y_max_m);
  for (int ring = 0; ring < 200; ++ring)
    for (int i = -ring; i <= ring; ++i)
      for (int j = -ring; j <= ring; ++j) {
        if (std::max(std::abs(i), std::abs(j)) != ring) continue;
        const double x = cx + 0.25 * i, y = cy + 0.25 * j;
        if (isFree(s, hall, x, y, z, 1.0)) return {x, y};
      }
  throw std::runtime_error("bench_sim: no free point near the hall centre");
}

}  // namespace

Json benchTerrestrialScan(const std::string& source_dir) {
  const Factory f = loadFactory(source_dir);
  const auto t_build = Clock::now();
  const sim::MeshScene mesh = sim::MeshScene::fromScene(f.scene);
  const double build_s = seconds(t_build, Clock::now());

  const sim::ScanSpec spec = sim::ScanSpec::terrestrial(0.1, 1.0);
  const Eigen::Vector2d xy = freePointNearCentre(mesh, f.files.hall, spec.model.sensor_height_m);
  const Eigen::Isometry3d pose = spec.sensorPose(xy.x(), xy.y());

  const auto t0 = Clock::now();
  const sim::SimulatedScan scan = sim::simulateScan(mesh, spec, pose, 20240601);
  const double scan_s = seconds(t0, Clock::now());
  const auto t_dirs = Clock::now();
  const auto dirs = raycast::directionSet(spec.model);
  const double dirs_s = seconds(t_dirs, Clock::now());
  // The scan a mission takes: the BLK360's effects (pointing error, incidence and signal losses,
  // mixed pixels) on, the direction set kept, into a kept buffer; the best of 3.
  sim::ScanSpec blk = spec;
  blk.effects = sim::ScanEffects::terrestrialBlk360();
  sim::SimulatedScan blk_scan;
  double blk_s = 1e300;
  for (int k = 0; k < 3; ++k) {
    const auto tb = Clock::now();
    sim::simulateScan(mesh, blk, dirs, pose, 20240601 + k, blk_scan);
    blk_s = std::min(blk_s, seconds(tb, Clock::now()));
  }

  // The baseline: OctoMap castRay on every 50th ray of the same set, on the factory at 0.1 m.
  world::VoxelGrid vox(world::GridGeometry::covering(f.scene.bounds(), 0.1));
  world::voxelizeSurface(f.scene.combinedMesh(), vox);
  const auto grid = raycast::StateGrid::fromVoxelGrid(vox, raycast::VoxelState::Free);
  const auto tree = raycast::toOctree(grid);
  const raycast::OctomapRayCaster octo(*tree, grid.geometry());
  constexpr std::size_t kStride = 50;
  std::vector<Eigen::Vector3f> subset;
  for (std::size_t i = 0; i < dirs.size(); i += kStride)
    subset.push_back((pose.linear() * dirs[i].cast<double>()).cast<float>());
  raycast::CastQuery q;
  q.max_range_m = spec.model.max_range_m;
  q.stop_at_unknown = false;
  std::vector<raycast::RayHit> octo_hits;
  const auto t_o = Clock::now();
  octo.castMany(pose.translation(), subset, q, octo_hits);
  const double octo_s = seconds(t_o, Clock::now());
  const double octo_est_s = octo_s * static_cast<double>(dirs.size()) / static_cast<double>(subset.size());
  // Agreement of the two on the subset: voxel-centre range within 0.2 m of the exact range.
  std::vector<double> exact(subset.size());
  mesh.intersectFan(pose.translation(), Eigen::Matrix3d::Identity(), subset.data(), subset.size(), 0.0,
                    spec.model.max_range_m, exact.data(), nullptr);
  // Agreement: OctoMap's hit-voxel centre within 0.2 m of the exact range. Grazing rays meet a
  // surface voxel well before the surface itself (the floor voxels are 0.1 m thick), so it is not 1;
  // the mean difference shows the bias of voxel hits (negative: nearer).
  std::size_t agree = 0, both = 0;
  double diff_sum = 0.0;
  for (std::size_t i = 0; i < subset.size(); ++i) {
    if (octo_hits[i].kind != raycast::HitKind::Occupied || !std::isfinite(exact[i])) continue;
    ++both;
    diff_sum += octo_hits[i].range_m - exact[i];
    agree += std::abs(octo_hits[i].range_m - exact[i]) <= 0.2;
  }

  const double rays = static_cast<double>(scan.num_rays);
  Json j = Json::object();
  j["terrestrial_scan.seconds"] = scan_s;
  j["terrestrial_scan.rays"] = static_cast<unsigned long>(scan.num_rays);
  j["terrestrial_scan.rays_per_s"] = rays / scan_s;
  j["terrestrial_scan.hits"] = static_cast<unsigned long>(scan.size());
  j["terrestrial_scan.bvh_build_s"] = build_s;
  j["terrestrial_scan.direction_set_s"] = dirs_s;  // included in seconds
  j["terrestrial_scan.blk360_effects_seconds"] = blk_s;
  j["terrestrial_scan.blk360_effects_points"] = static_cast<unsigned long>(blk_scan.size());
  j["terrestrial_scan.triangles"] = static_cast<unsigned long>(mesh.numTriangles());
  j["terrestrial_scan.sensor_position"] = Json::array({Json(pose.translation().x()), Json(pose.translation().y()),
                                                           Json(pose.translation().z())});
  j["terrestrial_scan.target_seconds"] = 5.0;
  j["terrestrial_scan.octomap_rays_timed"] = static_cast<unsigned long>(subset.size());
  j["terrestrial_scan.octomap_castray_s_timed"] = octo_s;
  j["terrestrial_scan.octomap_castray_s_estimated"] = octo_est_s;
  j["terrestrial_scan.octomap_rays_per_s"] = static_cast<double>(subset.size()) / octo_s;
  j["terrestrial_scan.ratio_octomap_estimated_to_embree"] = octo_est_s / scan_s;
  j["terrestrial_scan.octomap_agreement_0p2m"] = static_cast<double>(agree) / static_cast<double>(subset.size());
  j["terrestrial_scan.octomap_mean_range_diff_m"] = both ? diff_sum / static_cast<double>(both) : 0.0;
  return j;
}

Json benchLidarScan(const std::string& source_dir) {
  const Factory f = loadFactory(source_dir);
  const auto t_build = Clock::now();
  const sim::MeshScene mesh = sim::MeshScene::fromScene(f.scene);
  const double build_s = seconds(t_build, Clock::now());
  const sim::ScanSpec spec = sim::ScanSpec::os0_128(1.0);
  const auto dirs = raycast::directionSet(spec.model);
  if (dirs.size() != 2048u * 128u) throw std::logic_error("benchLidarScan: OS0-128 pattern is not 2048 x 128");

  // 20 free positions 1 m apart along the aisle through the free point near the centre (x first,
  // then y when x has too few).
  const Eigen::Vector2d c = freePointNearCentre(mesh, f.files.hall, spec.model.sensor_height_m);
  std::vector<Eigen::Vector2d> pos;
  for (int axis = 0; axis < 2 && pos.size() < 20; ++axis) {
    pos.clear();
    for (int k = 0; k < 100 && pos.size() < 20; ++k) {
      const int step = (k % 2 ? 1 : -1) * ((k + 1) / 2);  // 0, 1, -1, 2, -2, ...
      Eigen::Vector2d p = c;
      p[axis] += step;
      if (isFree(mesh, f.files.hall, p.x(), p.y(), spec.model.sensor_height_m, 0.5)) pos.push_back(p);
    }
  }
  if (pos.size() < 20) throw std::runtime_error("benchLidarScan: fewer than 20 free positions along an aisle");

  // As a renderer would: the direction set and the output buffers are kept from scan to scan.
  sim::SimulatedScan scan;
  sim::simulateScan(mesh, spec, dirs, spec.sensorPose(pos[0].x(), pos[0].y()), 0, scan);  // warm-up
  std::size_t hits = 0;
  const auto t0 = Clock::now();
  for (std::size_t k = 0; k < pos.size(); ++k) {
    sim::simulateScan(mesh, spec, dirs, spec.sensorPose(pos[k].x(), pos[k].y(), 0.1 * static_cast<double>(k)), k + 1, scan);
    hits += scan.size();
  }
  const double total_s = seconds(t0, Clock::now());
  // The same scans each into a fresh SimulatedScan (allocation and first-touch page faults included).
  const auto t1 = Clock::now();
  for (std::size_t k = 0; k < pos.size(); ++k)
    hits -= sim::simulateScan(mesh, spec, dirs, spec.sensorPose(pos[k].x(), pos[k].y(), 0.1 * static_cast<double>(k)), k + 1).size();
  const double fresh_s = seconds(t1, Clock::now());
  if (hits != 0) throw std::logic_error("benchLidarScan: reused and fresh scans differ");
  const double n = static_cast<double>(pos.size());
  Json j = Json::object();
  j["lidar_render.scans"] = static_cast<unsigned long>(pos.size());
  j["lidar_render.rays_per_scan"] = static_cast<unsigned long>(dirs.size());
  j["lidar_render.seconds"] = total_s;
  j["lidar_render.seconds_per_scan"] = total_s / n;
  j["lidar_render.scans_per_s"] = n / total_s;
  j["lidar_render.rays_per_s"] = n * static_cast<double>(dirs.size()) / total_s;
  j["lidar_render.hits_per_scan"] = static_cast<double>(scan.size());  // of the last scan
  j["lidar_render.scans_per_s_fresh_buffers"] = n / fresh_s;
  j["lidar_render.bvh_build_s"] = build_s;
  j["lidar_render.triangles"] = static_cast<unsigned long>(mesh.numTriangles());
  j["lidar_render.target_scans_per_s"] = 30.0;
  return j;
}

}  // namespace ess::bench
