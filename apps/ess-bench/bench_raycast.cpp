#include "bench_raycast.hpp"

#include "ess/io/world_io.hpp"
#include "ess/raycast/ray_caster.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/raycast/state_grid.hpp"
#include "ess/world/scene.hpp"
#include "ess/world/voxel_grid.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <random>
#include <stdexcept>

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Portable uniform [0, 1) from a fixed-seed mt19937_64 (whose output the standard fixes).
double uniform01(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * (1.0 / 9007199254740992.0); }

struct RaySet {
  std::vector<Eigen::Vector3d> origins;
  std::vector<Eigen::Vector3f> directions;  // cast from every origin
};

// Runs every (origin, direction) pair through `caster`; returns seconds, fills `out` in order.
double timeCaster(const raycast::RayCaster& caster, const std::vector<RaySet>& sets, const raycast::CastQuery& q,
                  std::vector<raycast::RayHit>& out) {
  out.clear();
  std::vector<raycast::RayHit> hits;
  double total = 0.0;
  for (const auto& s : sets)
    for (const auto& o : s.origins) {
      const auto t0 = Clock::now();
      caster.castMany(o, s.directions, q, hits);
      total += seconds(t0, Clock::now());
      out.insert(out.end(), hits.begin(), hits.end());
    }
  return total;
}

}  // namespace

Json benchRaycast(const std::string& source_dir) {
  const auto t_load = Clock::now();
  const auto w = io::loadWorld(source_dir + "/datasets/worlds/factory");
  const world::Scene scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  world::VoxelGrid vox(world::GridGeometry::covering(scene.bounds(), 0.1));
  world::voxelizeSurface(scene.combinedMesh(), vox);
  const auto grid = raycast::StateGrid::fromVoxelGrid(vox, raycast::VoxelState::Free);
  const auto& g = grid.geometry();
  const auto t_tree = Clock::now();
  const auto tree = raycast::toOctree(grid);
  const auto t_done = Clock::now();
  const auto back = raycast::StateGrid::fromOctree(*tree, g);
  const auto t_back = Clock::now();
  const bool roundtrip_exact = back.data() == grid.data();

  const raycast::DenseRayCaster dense(grid);
  const auto t_field = Clock::now();
  const raycast::SkipRayCaster skip(grid);  // the dense DDA with distance-field jumps (an experiment)
  const double field_build_s = seconds(t_field, Clock::now());
  const raycast::OctomapRayCaster octo(*tree, g);
  raycast::CastQuery q;
  q.max_range_m = 60.0;
  q.stop_at_unknown = false;

  // 20 candidate points at z = 1 m: a fixed-seed draw over the hall, kept where the voxel and all
  // voxels within 0.3 m are free and the way up reaches the roof (not inside or under an object).
  std::mt19937_64 rng(20240601);
  std::vector<Eigen::Vector3d> points;
  const int r_vox = static_cast<int>(std::lround(0.3 / g.resolution));
  for (int tries = 0; points.size() < 20 && tries < 100000; ++tries) {
    const Eigen::Vector3d p(w.hall.x_min_m + 0.5 + uniform01(rng) * (w.hall.x_max_m - w.hall.x_min_m - 1.0),
                            w.hall.y_min_m + 0.5 + uniform01(rng) * (w.hall.y_max_m - w.hall.y_min_m - 1.0), 1.0);
    const Eigen::Vector3i v = g.voxelOf(p);
    bool ok = true;
    for (int dz = -r_vox; dz <= r_vox && ok; ++dz)
      for (int dy = -r_vox; dy <= r_vox && ok; ++dy)
        for (int dx = -r_vox; dx <= r_vox && ok; ++dx) {
          if (dx * dx + dy * dy + dz * dz > r_vox * r_vox) continue;
          const Eigen::Vector3i n = v + Eigen::Vector3i(dx, dy, dz);
          ok = g.contains(n) && grid.at(n) == raycast::VoxelState::Free;
        }
    if (!ok) continue;
    const raycast::RayHit up = dense.cast(p, Eigen::Vector3d::UnitZ(), q);
    if (up.kind != raycast::HitKind::Occupied || g.center(up.voxel).z() < w.hall.height_m - 2 * g.resolution) continue;
    points.push_back(p);
  }
  if (points.size() < 20) throw std::runtime_error("benchRaycast: fewer than 20 free candidate points");

  std::vector<RaySet> sets(2);
  sets[0].origins = points;
  sets[0].directions = raycast::unitSphere(1.0);
  sets[1].origins.assign(points.begin(), points.begin() + 5);
  sets[1].directions = raycast::directionSet(raycast::ScannerModel::lidar(360.0 / 2048, 90.0 / 127));
  if (sets[1].directions.size() != 2048u * 128u) throw std::logic_error("benchRaycast: OS0 pattern is not 2048 x 128");

  // Warm-up (caches, page faults), then timed passes over the same rays: the dense caster before
  // and after OctoMap's (their mean, so that a load change on the machine during the long OctoMap
  // pass biases the ratio less), and the distance-field caster beside it.
  std::vector<raycast::RayHit> warm;
  dense.castMany(points[0], sets[0].directions, q, warm);
  skip.castMany(points[0], sets[0].directions, q, warm);
  std::vector<raycast::RayHit> hd, ho, hd2, hs;
  const double t_dense_1 = timeCaster(dense, sets, q, hd);
  const double t_skip = timeCaster(skip, sets, q, hs);
  const double t_octo = timeCaster(octo, sets, q, ho);
  const double t_dense_2 = timeCaster(dense, sets, q, hd2);
  const double t_dense = 0.5 * (t_dense_1 + t_dense_2);
  std::vector<raycast::RayHit> hd_os0;
  const double t_dense_os0 = timeCaster(dense, {sets[1]}, q, hd_os0);
  // The same caster one ray at a time (castMany without SIMD lanes: the traversal of cast()), the
  // baseline of the lanes in the same run.
  std::vector<raycast::RayHit> hd1;
  const int lanes_before = raycast::detail::setCastManyLanes(1);
  const double t_dense_single = timeCaster(dense, sets, q, hd1);
  raycast::detail::setCastManyLanes(lanes_before);
  const bool lanes_same = hd1.size() == hd.size() &&
                          std::equal(hd1.begin(), hd1.end(), hd.begin(), [](const auto& a, const auto& b) {
                            return a.kind == b.kind && a.voxel == b.voxel && a.range_m == b.range_m;
                          });

  // Agreement and exact DDA step counts (each step moves one axis by one voxel).
  const auto sameHit = [](const raycast::RayHit& a, const raycast::RayHit& b) {
    return a.kind == b.kind && (a.kind == raycast::HitKind::LeftMap || a.voxel == b.voxel);
  };
  std::size_t same = 0, same_skip = 0, steps = 0, kinds[4] = {0, 0, 0, 0};
  std::size_t r = 0;
  for (const auto& s : sets)
    for (const auto& o : s.origins) {
      const Eigen::Vector3i ov = g.voxelOf(o);
      for (std::size_t i = 0; i < s.directions.size(); ++i, ++r) {
        const auto& a = hd[r];
        same += sameHit(a, ho[r]);
        same_skip += sameHit(hs[r], ho[r]);
        steps += static_cast<std::size_t>((a.voxel - ov).cwiseAbs().sum());
        ++kinds[static_cast<int>(a.kind)];
      }
    }
  const double rays = static_cast<double>(hd.size());
  const std::size_t os0_rays = sets[1].origins.size() * sets[1].directions.size();
  double t_octo_os0 = 0.0;  // OctoMap time of the OS0 part, from a separate pass on one scan
  {
    std::vector<raycast::RayHit> tmp;
    const auto t0 = Clock::now();
    octo.castMany(sets[1].origins[0], sets[1].directions, q, tmp);
    t_octo_os0 = seconds(t0, Clock::now());
  }

  Json j = Json::object();
  j["raycast.rays"] = static_cast<unsigned long>(hd.size());
  j["raycast.caster"] = dense.name();
  j["raycast.rays_per_s_project"] = rays / t_dense;
  j["raycast.rays_per_s_octomap"] = rays / t_octo;
  j["raycast.ratio"] = t_octo / t_dense;
  j["raycast.hit_agreement"] = static_cast<double>(same) / rays;
  j["raycast.seconds_project_one_ray_at_a_time"] = t_dense_single;
  j["raycast.ratio_one_ray_at_a_time"] = t_octo / t_dense_single;
  j["raycast.lanes_speedup"] = t_dense_single / t_dense;
  j["raycast.lanes_hits_identical"] = lanes_same;
  j["raycast.rays_per_s_skip"] = rays / t_skip;
  j["raycast.ratio_skip"] = t_octo / t_skip;
  j["raycast.hit_agreement_skip"] = static_cast<double>(same_skip) / rays;
  j["raycast.voxel_steps_per_s_project"] = static_cast<double>(steps) / t_dense;
  j["raycast.voxel_steps_per_s_octomap"] = static_cast<double>(steps) / t_octo;
  j["raycast.mean_steps_per_ray"] = static_cast<double>(steps) / rays;
  j["raycast.os0_scan_s_project"] = t_dense_os0 / static_cast<double>(sets[1].origins.size());
  j["raycast.os0_scan_s_octomap"] = t_octo_os0;
  j["raycast.seconds_project"] = t_dense;
  j["raycast.seconds_project_passes"] = Json::array({Json(t_dense_1), Json(t_dense_2)});
  j["raycast.seconds_skip"] = t_skip;
  j["raycast.distance_field_s"] = field_build_s;
  j["raycast.seconds_octomap"] = t_octo;
  j["raycast.fraction_occupied"] = static_cast<double>(kinds[0]) / rays;
  j["raycast.fraction_max_range"] = static_cast<double>(kinds[2]) / rays;
  j["raycast.fraction_left_map"] = static_cast<double>(kinds[3]) / rays;
  j["raycast.grid_voxels"] = static_cast<unsigned long>(g.numVoxels());
  j["raycast.occupied_voxels"] = static_cast<unsigned long>(grid.count(raycast::VoxelState::Occupied));
  j["raycast.octree_leaves"] = static_cast<unsigned long>(tree->getNumLeafNodes());
  j["raycast.world_build_s"] = seconds(t_load, t_tree);
  j["raycast.octree_build_s"] = seconds(t_tree, t_done);
  j["raycast.from_octree_s"] = seconds(t_done, t_back);
  j["raycast.octree_roundtrip_exact"] = roundtrip_exact;
  j["raycast.os0_rays"] = static_cast<unsigned long>(os0_rays);
  j["raycast.target_ratio"] = 20.0;
  j["raycast.target_agreement"] = 0.995;
  return j;
}

}  // namespace ess::bench
