#include "bench_nbs_models.hpp"

#include "ess/io/fs.hpp"
#include "ess/io/world_io.hpp"
#include "ess/mission/mission_core.hpp"
#include "ess/nbs/coverage.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/nbs/static_model.hpp"
#include "ess/pk/visibility.hpp"
#include "ess/raycast/ray_caster.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/raycast/state_grid.hpp"
#include "ess/world/scene.hpp"
#include "ess/world/voxel_grid.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

constexpr int kScans = 10;
constexpr double kLidarMaxRange = 50.0;

struct Setup {
  std::unique_ptr<raycast::StateGrid> truth;
  std::vector<Eigen::Vector3d> origins;
  std::vector<std::vector<Eigen::Vector3f>> scans;
  double world_build_s = 0, scan_synth_s = 0;
};

// The midpoint of the ray's chord through voxel v: a point inside the hit voxel (a surface point
// of the mesh lies somewhere in that voxel; the distance to the voxel centre along the ray may
// fall into a free neighbour at grazing angles).
Eigen::Vector3f chordMidpoint(const world::GridGeometry& g, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                              const Eigen::Vector3i& v) {
  const Eigen::Vector3d lo = g.voxelMin(v), hi = lo + Eigen::Vector3d::Constant(g.resolution);
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) continue;
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 <= t1) || !std::isfinite(t1)) return g.center(v).cast<float>();
  return (o + d * (0.5 * (t0 + t1))).cast<float>();
}

// The factory truth (surfaces occupied, the rest free) and the OS0-128 scans along the first aisle.
// The scans are a stand-in for the Embree LiDAR: endpoint = the midpoint
// of the first occupied voxel's chord, within 50 m.
Setup makeSetup(const std::string& source_dir) {
  Setup s;
  const auto t0 = Clock::now();
  const auto w = io::loadWorld(source_dir + "/datasets/worlds/factory");
  const world::Scene scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  world::VoxelGrid vox(world::GridGeometry::covering(scene.bounds(), 0.1));
  world::voxelizeSurface(scene.combinedMesh(), vox);
  s.truth = std::make_unique<raycast::StateGrid>(raycast::StateGrid::fromVoxelGrid(vox, raycast::VoxelState::Free));
  const auto t1 = Clock::now();
  s.world_build_s = seconds(t0, t1);
  const auto& g = s.truth->geometry();
  const auto dirs = raycast::directionSet(raycast::ScannerModel::lidar(360.0 / 2048, 90.0 / 127));
  if (dirs.size() != 2048u * 128u) throw std::logic_error("bench_nbs_models: OS0 pattern is not 2048 x 128");
  const raycast::DenseRayCaster caster(*s.truth);
  raycast::CastQuery q;
  q.max_range_m = kLidarMaxRange;
  std::vector<raycast::RayHit> hits;
  for (int i = 0; i < kScans; ++i) {
    const Eigen::Vector3d o(-22.95 + i, -14.95, 1.0);
    if (!g.contains(g.voxelOf(o)) || s.truth->at(g.voxelOf(o)) != raycast::VoxelState::Free)
      throw std::runtime_error("bench_nbs_models: scan origin in an occupied voxel or outside the grid");
    caster.castMany(o, dirs, q, hits);
    std::vector<Eigen::Vector3f> pts;
    pts.reserve(hits.size());
    for (std::size_t k = 0; k < hits.size(); ++k)
      if (hits[k].kind == raycast::HitKind::Occupied) pts.push_back(chordMidpoint(g, o, dirs[k].cast<double>(), hits[k].voxel));
    s.origins.push_back(o);
    s.scans.push_back(std::move(pts));
  }
  s.scan_synth_s = seconds(t1, Clock::now());
  return s;
}

Eigen::Isometry3d poseAt(const Eigen::Vector3d& o) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();  // heading +x, along the aisle
  p.translation() = o;
  return p;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Jaccard index of the voxels in state `s` in both grids (1 when both have none).
double jaccard(const raycast::StateGrid& a, const raycast::StateGrid& b, raycast::VoxelState s) {
  const auto v = static_cast<std::uint8_t>(s);
  std::size_t both = 0, either = 0;
  const auto& x = a.data();
  const auto& y = b.data();
  for (std::size_t i = 0; i < x.size(); ++i) {
    const bool p = x[i] == v, q = y[i] == v;
    both += p && q;
    either += p || q;
  }
  return either ? static_cast<double>(both) / static_cast<double>(either) : 1.0;
}

}  // namespace

Json benchLidarIntegrate(const std::string& source_dir) {
  const Setup s = makeSetup(source_dir);
  const auto& g = s.truth->geometry();
  nbs::IntegrateOptions opt;
  opt.max_range_m = kLidarMaxRange;

  // The 10 scans one after the other into one fresh model (the 10th runs the eraser).
  nbs::DynamicModel model(g);
  std::vector<double> ms;
  std::vector<nbs::IntegrateStats> stats;
  for (int i = 0; i < kScans; ++i) {
    const auto t0 = Clock::now();
    stats.push_back(model.integrateScan(poseAt(s.origins[i]), s.scans[i], opt));
    ms.push_back(1e3 * seconds(t0, Clock::now()));
  }
  std::size_t points = 0;
  for (const auto& sc : s.scans) points += sc.size();
  // The same scans with every voxel of every ray walked (the reference of the skipping walk).
  nbs::DynamicModel ref_model(g);
  nbs::IntegrateOptions ref_opt = opt;
  ref_opt.skip_settled_blocks = false;
  std::vector<double> ref_ms;
  bool same_as_ref = true;
  for (int i = 0; i < kScans; ++i) {
    const auto t0 = Clock::now();
    const auto st = ref_model.integrateScan(poseAt(s.origins[i]), s.scans[i], ref_opt);
    ref_ms.push_back(1e3 * seconds(t0, Clock::now()));
    same_as_ref = same_as_ref && st.voxels_freed == stats[i].voxels_freed && st.voxels_erased == stats[i].voxels_erased &&
                  st.voxel_steps == stats[i].voxel_steps && st.voxels_occupied == stats[i].voxels_occupied;
  }
  same_as_ref = same_as_ref && ref_model.grid().data() == model.grid().data();
  // A hall mostly seen (the mission's case after its first scans): the model starts as the truth
  // (its free and occupied voxels known, the unknown ones unknown), then the 10 scans, with the
  // skipping walk and with the reference walk, one after the other.
  double settled_ms = 0, settled_ref_ms = 0;
  bool settled_same = true;
  {
    nbs::DynamicModel skip_m(g), ref_m(g);
    skip_m.restore(s.truth->data(), 0);
    ref_m.restore(s.truth->data(), 0);
    for (int i = 0; i < kScans; ++i) {
      const auto t0 = Clock::now();
      const auto a = skip_m.integrateScan(poseAt(s.origins[i]), s.scans[i], opt);
      const auto t1 = Clock::now();
      const auto b = ref_m.integrateScan(poseAt(s.origins[i]), s.scans[i], ref_opt);
      settled_ms += 1e3 * seconds(t0, t1);
      settled_ref_ms += 1e3 * seconds(t1, Clock::now());
      settled_same = settled_same && a.voxels_freed == b.voxels_freed && a.voxels_erased == b.voxels_erased &&
                     a.voxel_steps == b.voxel_steps;
    }
    settled_same = settled_same && skip_m.grid().data() == ref_m.grid().data();
  }

  // The first scan alone: deduplicated (as above) and exact (one ray per point), against OctoMap.
  nbs::DynamicModel single(g), exact(g);
  single.integrateScan(poseAt(s.origins[0]), s.scans[0], opt);
  nbs::IntegrateOptions exact_opt = opt;
  exact_opt.dedup_endpoints = false;
  const auto te0 = Clock::now();
  const auto exact_stats = exact.integrateScan(poseAt(s.origins[0]), s.scans[0], exact_opt);
  const double exact_ms = 1e3 * seconds(te0, Clock::now());

  // OctoMap baseline: insertPointCloud of the same first scan. OctoMap applies no operator filter:
  // the filtered points are left out of its cloud too, so that both integrate the same points.
  octomap::Pointcloud cloud;
  {
    const Eigen::Vector3d o = s.origins[0];
    for (const auto& p : s.scans[0]) {
      const Eigen::Vector3d d = p.cast<double>() - o;
      const double dxy = std::hypot(d.x(), d.y());
      const bool rear = dxy > 0 && dxy < opt.operator_range_m && -d.x() >= dxy * std::cos(M_PI / 6.0);
      if (!rear) cloud.push_back(p.x(), p.y(), p.z());
    }
  }
  octomap::OcTree tree(g.resolution);
  const octomap::point3d origin(static_cast<float>(s.origins[0].x()), static_cast<float>(s.origins[0].y()),
                                static_cast<float>(s.origins[0].z()));
  const auto to0 = Clock::now();
  tree.insertPointCloud(cloud, origin, kLidarMaxRange);
  const double octo_ms = 1e3 * seconds(to0, Clock::now());
  const auto octo_grid = raycast::StateGrid::fromOctree(tree, g);

  const auto tc0 = Clock::now();
  const auto cov = nbs::compareModels(*s.truth, model.grid());
  const double compare_ms = 1e3 * seconds(tc0, Clock::now());

  const auto te1 = Clock::now();
  const auto exported = model.exportOctree();
  const double export_ms = 1e3 * seconds(te1, Clock::now());

  const double med = median(ms);
  Json j = Json::object();
  j["lidar_integrate.ms"] = med;
  j["lidar_integrate.reference_walk_ms"] = median(ref_ms);
  j["lidar_integrate.reference_walk_ms_per_scan"] = Json(std::vector<double>(ref_ms.begin(), ref_ms.end()));
  j["lidar_integrate.same_as_reference_walk"] = same_as_ref;
  j["lidar_integrate.settled_ms"] = settled_ms / kScans;
  j["lidar_integrate.settled_reference_walk_ms"] = settled_ref_ms / kScans;
  j["lidar_integrate.settled_speedup"] = settled_ref_ms / settled_ms;
  j["lidar_integrate.settled_same_as_reference_walk"] = settled_same;
  j["lidar_integrate.ms_per_scan"] = Json(std::vector<double>(ms.begin(), ms.end()));
  j["lidar_integrate.ms_first_scan"] = ms.front();
  j["lidar_integrate.ms_eraser_scan"] = ms.back();
  j["lidar_integrate.eraser_ran_on_10th"] = stats.back().eraser_ran;
  j["lidar_integrate.octomap_ms"] = octo_ms;
  j["lidar_integrate.ratio"] = octo_ms / med;
  j["lidar_integrate.points"] = static_cast<unsigned long>(s.scans[0].size());
  j["lidar_integrate.points_mean_per_scan"] = static_cast<double>(points) / kScans;
  j["lidar_integrate.beams_per_scan"] = 2048UL * 128UL;
  j["lidar_integrate.target_ms"] = 100.0;
  j["lidar_integrate.exact_ms"] = exact_ms;
  j["lidar_integrate.rays_cast_first_scan"] = static_cast<unsigned long>(stats.front().rays_cast);
  j["lidar_integrate.rays_cast_exact"] = static_cast<unsigned long>(exact_stats.rays_cast);
  j["lidar_integrate.endpoint_voxels_first_scan"] = static_cast<unsigned long>(stats.front().endpoint_voxels);
  j["lidar_integrate.voxel_steps_first_scan"] = static_cast<unsigned long>(stats.front().voxel_steps);
  j["lidar_integrate.points_operator_first_scan"] = static_cast<unsigned long>(stats.front().points_operator);
  j["lidar_integrate.voxels_erased_10th_scan"] = static_cast<unsigned long>(stats.back().voxels_erased);
  j["lidar_integrate.octomap_points"] = static_cast<unsigned long>(cloud.size());
  j["lidar_integrate.octomap_jaccard_occupied_dedup"] = jaccard(single.grid(), octo_grid, raycast::VoxelState::Occupied);
  j["lidar_integrate.octomap_jaccard_free_dedup"] = jaccard(single.grid(), octo_grid, raycast::VoxelState::Free);
  j["lidar_integrate.octomap_jaccard_occupied_exact"] = jaccard(exact.grid(), octo_grid, raycast::VoxelState::Occupied);
  j["lidar_integrate.octomap_jaccard_free_exact"] = jaccard(exact.grid(), octo_grid, raycast::VoxelState::Free);
  j["lidar_integrate.dynamic_S"] = nbs::similarityS(cov);
  j["lidar_integrate.dynamic_S_M"] = nbs::similaritySM(cov);
  j["lidar_integrate.dynamic_M_f"] = static_cast<unsigned long>(cov.M_f);
  j["lidar_integrate.dynamic_M_o"] = static_cast<unsigned long>(cov.M_o);
  j["lidar_integrate.compare_models_ms"] = compare_ms;
  j["lidar_integrate.export_octree_ms"] = export_ms;
  j["lidar_integrate.export_leaves"] = static_cast<unsigned long>(exported->getNumLeafNodes());
  j["lidar_integrate.world_build_s"] = s.world_build_s;
  j["lidar_integrate.scan_synth_s_per_scan"] = s.scan_synth_s / kScans;
  return j;
}

Json benchStaticEstimate(const std::string& source_dir) {
  const Setup s = makeSetup(source_dir);
  const auto& g = s.truth->geometry();
  nbs::IntegrateOptions opt;
  opt.max_range_m = kLidarMaxRange;
  nbs::DynamicModel model(g);
  for (int i = 0; i < kScans; ++i) model.integrateScan(poseAt(s.origins[i]), s.scans[i], opt);

  const double min_r = 0.6, max_r = 60.0;  // the terrestrial scanner (ScannerModel::terrestrial)
  const std::vector<Eigen::Vector3d> sps = {s.origins[0], s.origins[4], s.origins[9]};
  raycast::StateGrid stat(g, raycast::VoxelState::Unknown);
  const auto t0 = Clock::now();
  const auto st = nbs::estimateStaticScans(model.grid(), stat, sps, min_r, max_r);
  const double total_s = seconds(t0, Clock::now());
  // The baseline in the same run: the casts one at a time (as before they were batched), which
  // must give the same grid and stats.
  raycast::StateGrid stat_ref(g, raycast::VoxelState::Unknown);
  nbs::StaticEstimateStats st_ref;
  const auto tr = Clock::now();
  for (const auto& o : sps) {
    const auto one = nbs::detail::estimateStaticScanOneRayAtATime(model.grid(), stat_ref, o, min_r, max_r);
    st_ref.casts += one.casts;
    st_ref.voxels_visible += one.voxels_visible;
    st_ref.voxels_freed += one.voxels_freed;
  }
  const double ref_s = seconds(tr, Clock::now());
  const bool same_as_ref = stat_ref.data() == stat.data() && st_ref.casts == st.casts &&
                           st_ref.voxels_visible == st.voxels_visible && st_ref.voxels_freed == st.voxels_freed;

  // The batched casts (every test cast, exact_visibility false) beside the fast exact test, which
  // must give the same grid and stats.
  raycast::StateGrid stat_cast(g, raycast::VoxelState::Unknown);
  nbs::StaticEstimateOptions casts_only;
  casts_only.exact_visibility = false;
  const auto tc = Clock::now();
  const auto st_cast = nbs::estimateStaticScans(model.grid(), stat_cast, sps, min_r, max_r, casts_only);
  const double cast_s = seconds(tc, Clock::now());
  const bool same_as_casts = stat_cast.data() == stat.data() && st_cast.casts == st.casts &&
                             st_cast.voxels_visible == st.voxels_visible && st_cast.voxels_freed == st.voxels_freed &&
                             st_cast.voxels_occupied == st.voxels_occupied;

  // The visibility test alone (pk::visibility3DReverse) from the first SP on the same model.
  const pk::OccupiedIndex index(model.grid(), -1e9, 1e9);
  const raycast::DenseRayCaster caster(model.grid());
  const auto t1 = Clock::now();
  const auto seen = pk::visibility3DReverse(caster, index, sps[0], min_r, max_r);
  const double vis_s = seconds(t1, Clock::now());

  // On a hall already seen (the dynamic model is the truth grid: benchmark set-up only, as
  // lidar_integrate's settled case) and a static model estimated from 3 SPs, 5 more SPs: their
  // walks skip the settled blocks (fewer than half hold a carvable Unknown voxel there) beside the
  // plain walks on a copy, which must give the same grid and stats.
  // There most tested voxels are hidden: the fast exact test beside the batched casts as well.
  raycast::StateGrid settled(g, raycast::VoxelState::Unknown), settled_plain(g, raycast::VoxelState::Unknown);
  nbs::estimateStaticScans(*s.truth, settled, sps, min_r, max_r);
  settled_plain.data() = settled.data();
  raycast::StateGrid settled_cast(g, raycast::VoxelState::Unknown);
  settled_cast.data() = settled.data();
  nbs::StaticEstimateOptions plain_walks;
  plain_walks.skip_settled_blocks = false;
  double settled_s = 0, settled_plain_s = 0, settled_cast_s = 0;
  std::size_t settled_skipping = 0;
  bool settled_same = true;
  const std::vector<int> later = {1, 3, 5, 7, 8};
  for (const int k : later) {
    const Eigen::Vector3d& o = s.origins[static_cast<std::size_t>(k)];
    const auto ta = Clock::now();
    const auto a = nbs::estimateStaticScan(*s.truth, settled, o, min_r, max_r);
    const auto tb = Clock::now();
    const auto b = nbs::estimateStaticScan(*s.truth, settled_plain, o, min_r, max_r, plain_walks);
    const auto tc2 = Clock::now();
    const auto c = nbs::estimateStaticScan(*s.truth, settled_cast, o, min_r, max_r, casts_only);
    settled_s += seconds(ta, tb);
    settled_plain_s += seconds(tb, tc2);
    settled_cast_s += seconds(tc2, Clock::now());
    settled_same = settled_same && a.casts == c.casts && a.voxels_visible == c.voxels_visible &&
                   a.voxels_occupied == c.voxels_occupied && a.voxels_freed == c.voxels_freed && a.exact_scans == 1;
    settled_skipping += a.skipping_scans;
    settled_same = settled_same && a.casts == b.casts && a.voxels_visible == b.voxels_visible &&
                   a.voxels_occupied == b.voxels_occupied && a.voxels_freed == b.voxels_freed;
  }
  settled_same = settled_same && settled.data() == settled_plain.data() && settled.data() == settled_cast.data();

  const auto cov = nbs::compareModels(*s.truth, stat);
  // The conservative variant: only voxels the LiDAR saw free become free.
  raycast::StateGrid stat_known(g, raycast::VoxelState::Unknown);
  nbs::StaticEstimateOptions known;
  known.carve_unknown = false;
  const auto t2 = Clock::now();
  nbs::estimateStaticScans(model.grid(), stat_known, sps, min_r, max_r, known);
  const double known_s = seconds(t2, Clock::now());
  const auto cov_known = nbs::compareModels(*s.truth, stat_known);
  Json j = Json::object();
  j["static_estimate.seconds_per_sp"] = total_s / static_cast<double>(sps.size());
  j["static_estimate.one_ray_at_a_time.seconds_per_sp"] = ref_s / static_cast<double>(sps.size());
  j["static_estimate.speedup_over_one_ray_at_a_time"] = ref_s / total_s;
  j["static_estimate.same_as_one_ray_at_a_time"] = same_as_ref;
  j["static_estimate.exact_scans"] = static_cast<unsigned long>(st.exact_scans);  // tested by pk::ExactVisibility
  j["static_estimate.batched_casts.seconds_per_sp"] = cast_s / static_cast<double>(sps.size());
  j["static_estimate.speedup_over_batched_casts"] = cast_s / total_s;
  j["static_estimate.same_as_batched_casts"] = same_as_casts;
  j["static_estimate.sps"] = static_cast<unsigned long>(sps.size());
  j["static_estimate.skipping_scans"] = static_cast<unsigned long>(st.skipping_scans);  // walks skipped settled blocks
  const double n_later = static_cast<double>(later.size());
  j["static_estimate.settled_sps"] = static_cast<unsigned long>(later.size());
  j["static_estimate.settled_seconds_per_sp"] = settled_s / n_later;
  j["static_estimate.settled_plain_walks_seconds_per_sp"] = settled_plain_s / n_later;
  j["static_estimate.settled_skipping_scans"] = static_cast<unsigned long>(settled_skipping);
  j["static_estimate.settled_same_as_plain_walks"] = settled_same;  // and as the batched casts
  j["static_estimate.settled_batched_casts_seconds_per_sp"] = settled_cast_s / n_later;
  j["static_estimate.visibility3d_reverse_s"] = vis_s;
  j["static_estimate.visible_first_sp_reverse"] = static_cast<unsigned long>(seen.count());
  j["static_estimate.dynamic_occupied_voxels"] = static_cast<unsigned long>(model.grid().count(raycast::VoxelState::Occupied));
  j["static_estimate.voxels_tested"] = static_cast<unsigned long>(st.voxels_tested);
  j["static_estimate.voxels_enclosed"] = static_cast<unsigned long>(st.voxels_enclosed);
  j["static_estimate.casts"] = static_cast<unsigned long>(st.casts);
  j["static_estimate.voxels_visible"] = static_cast<unsigned long>(st.voxels_visible);
  j["static_estimate.static_occupied"] = static_cast<unsigned long>(stat.count(raycast::VoxelState::Occupied));
  j["static_estimate.static_free"] = static_cast<unsigned long>(stat.count(raycast::VoxelState::Free));
  j["static_estimate.static_S"] = nbs::similarityS(cov);
  j["static_estimate.static_S_M"] = nbs::similaritySM(cov);
  j["static_estimate.static_M_f"] = static_cast<unsigned long>(cov.M_f);
  j["static_estimate.static_M_o"] = static_cast<unsigned long>(cov.M_o);
  j["static_estimate.known_free_only.seconds_per_sp"] = known_s / static_cast<double>(sps.size());
  j["static_estimate.known_free_only.static_free"] = static_cast<unsigned long>(stat_known.count(raycast::VoxelState::Free));
  j["static_estimate.known_free_only.static_S"] = nbs::similarityS(cov_known);
  j["static_estimate.known_free_only.static_S_M"] = nbs::similaritySM(cov_known);
  j["static_estimate.known_free_only.static_M_o"] = static_cast<unsigned long>(cov_known.M_o);
  j["static_estimate.dynamic_S"] = nbs::similarityS(nbs::compareModels(*s.truth, model.grid()));
  return j;
}

Json benchPlannerState(const std::string& source_dir, const std::string& scratch_dir) {
  const Setup s = makeSetup(source_dir);
  mission::MissionConfig mc;
  mc.strategy = mission::Strategy::EssWithoutPk;  // no PK planning: the models are what is measured
  mc.lidar.max_range_m = kLidarMaxRange;
  mission::MissionCore core(*s.truth, s.origins[0].head<2>(), mc);
  std::vector<double> integrate_ms;
  for (int i = 0; i < kScans; ++i) {
    const auto t0 = Clock::now();
    core.onLidarScan(poseAt(s.origins[i]), s.scans[i]);
    integrate_ms.push_back(1e3 * seconds(t0, Clock::now()));
  }
  const auto a = core.next();  // the start scan: the static model estimated from it
  if (a.kind != mission::Action::Kind::ScanHere) throw std::logic_error("bench planner_state: no start scan");
  core.onTerrestrialScanDone();
  std::vector<double> save_ms, write_ms, restore_ms;
  std::string bytes;
  const std::string path = scratch_dir + "/planner_state.bin";
  for (int r = 0; r < 5; ++r) {
    auto t0 = Clock::now();
    bytes = core.saveState();
    save_ms.push_back(1e3 * seconds(t0, Clock::now()));
    t0 = Clock::now();
    io::writeFileAtomic(path, bytes);  // fsync'd, as the planner writes it
    write_ms.push_back(1e3 * seconds(t0, Clock::now()));
  }
  mission::MissionCore again(*s.truth, s.origins[0].head<2>(), mc);
  for (int r = 0; r < 5; ++r) {
    const auto t0 = Clock::now();
    again.restoreState(io::readFile(path));
    restore_ms.push_back(1e3 * seconds(t0, Clock::now()));
  }
  const std::size_t raw = core.dynamicModel().data().size() + core.staticModel().data().size();
  Json j = Json::object();
  j["planner_state.voxels"] = static_cast<unsigned long>(core.dynamicModel().data().size());
  j["planner_state.bytes"] = static_cast<unsigned long>(bytes.size());
  j["planner_state.raw_model_bytes"] = static_cast<unsigned long>(raw);
  j["planner_state.compression_ratio"] = static_cast<double>(raw) / static_cast<double>(bytes.size());
  j["planner_state.save_ms"] = median(save_ms);
  j["planner_state.write_ms"] = median(write_ms);
  j["planner_state.restore_ms"] = median(restore_ms);
  j["planner_state.restored_identical"] = again.saveState() == bytes;
  j["planner_state.integrate_ms_per_scan"] = median(integrate_ms);
  // What one state written every [planner] state_every_sweeps = 10 integrated sweeps adds to them.
  j["planner_state.overhead_per_10_sweeps"] = (median(save_ms) + median(write_ms)) / (10 * median(integrate_ms));
  std::error_code ec;
  std::filesystem::remove(path, ec);
  return j;
}

}  // namespace ess::bench
