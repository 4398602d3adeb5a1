#include "ess/pipeline/offline.hpp"

#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/nbs/coverage.hpp"
#include "ess/nbs/static_model.hpp"
#include "ess/pipeline/pictures.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ini.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::pipeline {

Strategy parseStrategy(const std::string& s) {
  if (s == "ess_pk") return Strategy::EssWithPk;
  if (s == "ess_nopk") return Strategy::EssWithoutPk;
  if (s == "frontier") return Strategy::Frontier;
  throw std::invalid_argument("unknown strategy '" + s + "' (expected ess_pk, ess_nopk or frontier)");
}

const char* toString(Strategy s) {
  return s == Strategy::EssWithPk ? "ess_pk" : s == Strategy::EssWithoutPk ? "ess_nopk" : "frontier";
}

OfflineParams readOfflineParams(const std::string& path) {
  OfflineParams p;
  p.plan = readPlanParams(path);
  const detail::Ini ini(path);
  const std::string o = "offline", n = "nbs";
  if (ini.has(o, "strategy")) p.strategy = static_cast<Strategy>(ini.choice(o, "strategy", {"ess_pk", "ess_nopk", "frontier"}, 0));
  p.total_scans = static_cast<int>(ini.integer(o, "total_scans", p.total_scans));
  p.pk_sps = static_cast<int>(ini.integer(o, "pk_sps", p.pk_sps));
  p.ang_comb = static_cast<int>(ini.integer(o, "ang_comb", p.ang_comb));
  p.sensor_height_m = ini.number(o, "sensor_height_m", p.sensor_height_m);
  p.terrestrial_res_deg = ini.number(o, "terrestrial_res_deg", p.terrestrial_res_deg);
  p.save_scans = ini.boolean(o, "save_scans", p.save_scans);
  p.return_to_start = ini.boolean(o, "return_to_start", p.return_to_start);
  p.seed = ini.count(o, "seed", p.seed);
  p.time_budget_s = ini.number(o, "time_budget_s", p.time_budget_s);
  p.robot_speed_mps = ini.number(o, "robot_speed_mps", p.robot_speed_mps);
  p.scan_duration_s = ini.number(o, "scan_duration_s", p.scan_duration_s);
  p.lidar.operator_filter = ini.boolean(o, "operator_filter", p.lidar.operator_filter);
  p.lidar.eraser_period = static_cast<int>(ini.integer(o, "eraser_period", p.lidar.eraser_period));
  p.static_carve_unknown = ini.boolean(o, "static_carve_unknown", p.static_carve_unknown);
  p.lidar_spacing_m = ini.number(o, "lidar_spacing_m", p.lidar_spacing_m);
  p.nbs_division = ini.boolean(o, "nbs_division", p.nbs_division);
  p.gain_lidar_free = ini.boolean(n, "gain_lidar_free", p.gain_lidar_free);
  auto& c = p.nbs;
  c.neighbourhood_m = ini.number(n, "neighbourhood_m", c.neighbourhood_m);
  c.target_samples = static_cast<int>(ini.integer(n, "target_samples", c.target_samples));
  c.min_candidates = static_cast<int>(ini.integer(n, "min_candidates", c.min_candidates));
  c.enlarge_factor = ini.number(n, "enlarge_factor", c.enlarge_factor);
  c.max_enlargements = static_cast<int>(ini.integer(n, "max_enlargements", c.max_enlargements));
  c.low_gain = ini.count(n, "low_gain", c.low_gain);
  c.screen_res_deg = ini.number(n, "screen_res_deg", c.screen_res_deg);
  c.screen_keep = static_cast<int>(ini.integer(n, "screen_keep", c.screen_keep));
  c.disturbance_sigma_m = ini.number(n, "disturbance_sigma_m", c.disturbance_sigma_m);
  c.retries = static_cast<int>(ini.integer(n, "retries", c.retries));
  c.min_distance_m = ini.number(n, "min_distance_m", c.min_distance_m);
  c.robot_radius_m = ini.number(n, "robot_radius_m", c.robot_radius_m);
  c.gain_res_deg = ini.number(n, "gain_res_deg", c.gain_res_deg);
  c.gain_z_min_m = ini.number(n, "gain_z_min_m", c.gain_z_min_m);
  c.gain_z_max_m = ini.number(n, "gain_z_max_m", c.gain_z_max_m);
  c.min_gain = ini.count(n, "min_gain", c.min_gain);
  try {
    c.checkValid();
    if (p.total_scans < 1) throw std::invalid_argument("offline: total_scans must be >= 1");
    if (p.pk_sps < 1) throw std::invalid_argument("offline: pk_sps must be >= 1");
    if (p.ang_comb < 0 || p.ang_comb > 2) throw std::invalid_argument("offline: ang_comb must be 0, 1 or 2");
    if (!(p.sensor_height_m > 0)) throw std::invalid_argument("offline: sensor_height_m must be positive");
    if (p.terrestrial_res_deg < 0) throw std::invalid_argument("offline: terrestrial_res_deg must be >= 0");
    if (p.time_budget_s < 0) throw std::invalid_argument("offline: time_budget_s must be >= 0");
    if (!(p.robot_speed_mps > 0)) throw std::invalid_argument("offline: robot_speed_mps must be positive");
    if (p.scan_duration_s < 0) throw std::invalid_argument("offline: scan_duration_s must be >= 0");
    if (p.lidar_spacing_m < 0) throw std::invalid_argument("offline: lidar_spacing_m must be >= 0");
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
  return p;
}

namespace {

raycast::StateGrid voxelized(const world::Scene& scene, const world::GridGeometry& geo) {
  world::VoxelGrid g(geo);
  world::voxelizeSurface(scene.combinedMesh(), g);
  return raycast::StateGrid::fromVoxelGrid(g, raycast::VoxelState::Free);
}

double legLength(const std::vector<Eigen::Vector2i>& cells, double res) {
  double l = 0;
  for (std::size_t k = 1; k < cells.size(); ++k) l += (cells[k] - cells[k - 1]).cast<double>().norm() * res;
  return l;
}

// The free cell nearest to `p` (within 1 m), for legs that start or end on an inflated cell.
Eigen::Vector2i freeCellNear(const pk::Grid2D& g, const Eigen::Vector2d& p) {
  const Eigen::Vector2i c = pk::cellOf(g, p);
  const int r = static_cast<int>(std::ceil(1.0 / g.resolution));
  Eigen::Vector2i best = c;
  int bd = std::numeric_limits<int>::max();
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const int i = c.x() + dx, j = c.y() + dy;
      if (!g.contains(i, j) || g.at(i, j)) continue;
      if (dx * dx + dy * dy < bd) { bd = dx * dx + dy * dy; best = {i, j}; }
    }
  return best;
}

void writeTree(const std::string& path, const raycast::StateGrid& grid) {
  const auto tree = raycast::toOctree(grid);
  if (!tree->writeBinary(path)) throw IoError(path + ": cannot write OctoMap file");
}

}  // namespace

OfflineResult runOffline(const std::string& prior_dir, const std::string& truth_dir, const OfflineParams& P,
                         const std::string& run_dir, const std::function<void(std::size_t, std::size_t)>& progress) {
  using Clock = std::chrono::steady_clock;
  fs::create_directories(run_dir + "/scans");
  const double res = P.plan.resolution_m;

  // Ground truth: the mesh the scanners see and its voxel model; the prior on the same grid.
  const auto tw = io::loadWorld(truth_dir);
  const auto truth_scene = world::buildScene(tw.hall, tw.layout, tw.templates, tw.layout_path);
  const sim::MeshScene mesh = sim::MeshScene::fromScene(truth_scene);
  const world::GridGeometry geo = world::GridGeometry::covering(truth_scene.bounds(), res);
  const raycast::StateGrid truth = voxelized(truth_scene, geo);
  const auto pw = io::loadWorld(prior_dir);
  const auto prior_scene = world::buildScene(pw.hall, pw.layout, pw.templates, pw.layout_path);
  const raycast::StateGrid prior = voxelized(prior_scene, geo);
  const Eigen::Vector2d start = pw.hall.start_xy;

  sim::AngComb comb = sim::angComb(P.ang_comb, P.sensor_height_m);
  if (P.terrestrial_res_deg > 0) comb.terrestrial.model.h_res_deg = comb.terrestrial.model.v_res_deg = P.terrestrial_res_deg;
  const auto& tmodel = comb.terrestrial.model;

  nbs::DynamicModel dyn(geo);
  nbs::DynamicModel ter(geo);
  nbs::IntegrateOptions ter_opt;
  ter_opt.operator_filter = false;
  ter_opt.eraser_period = 0;
  ter_opt.max_range_m = tmodel.max_range_m;
  nbs::IntegrateOptions lid_opt = P.lidar;
  lid_opt.max_range_m = comb.lidar.model.max_range_m;
  raycast::StateGrid stat(geo, raycast::VoxelState::Unknown);
  nbs::StaticEstimateOptions sopt;
  sopt.carve_unknown = P.static_carve_unknown;

  OfflineResult R;
  std::vector<std::vector<Eigen::Vector2i>> legs;  // for the picture
  Eigen::Vector2d cur = start, heading(1, 0);
  Rng rng(P.seed);
  double path = 0;
  std::vector<double> decisions;
  std::vector<Eigen::Vector2d> visited;

  int record_part = -1;  // the NBS part of the next scan (model division), -1 none
  auto scanAt = [&](const Eigen::Vector2d& xy, const std::string& phase, std::size_t gain, double decision_s) {
    ScanRecord rec;
    rec.index = static_cast<int>(R.scans.size()) + 1;
    rec.phase = phase;
    rec.xy = xy;
    rec.path_m = path;
    rec.gain = gain;
    rec.decision_s = decision_s;
    rec.part = record_part;
    const double yaw = std::atan2(heading.y(), heading.x());
    const auto lpose = comb.lidar.sensorPose(xy.x(), xy.y(), yaw);
    const auto tpose = comb.terrestrial.sensorPose(xy.x(), xy.y(), yaw);
    const auto lscan = sim::simulateScan(mesh, comb.lidar, lpose, P.seed * 1000003ULL + 2 * rec.index);
    const auto tscan = sim::simulateScan(mesh, comb.terrestrial, tpose, P.seed * 1000003ULL + 2 * rec.index + 1);
    dyn.integrateScan(lpose, lscan.points_world, lid_opt);
    ter.integrateScan(tpose, tscan.points_world, ter_opt);
    rec.lidar_points = lscan.size();
    rec.terrestrial_points = tscan.size();
    if (P.save_scans) {
      char name[64];
      std::snprintf(name, sizeof name, "scans/scan_%02d.ply", rec.index);
      rec.scan_file = name;
      io::writeScan(run_dir + "/" + name, tscan.points_world, tscan.labels, tpose,
                    {{"sensor", "terrestrial"}, {"phase", phase}, {"index", std::to_string(rec.index)}});
    }
    const auto ct = nbs::compareModels(truth, ter.grid());
    const auto cl = nbs::compareModels(truth, dyn.grid());
    rec.S_terrestrial = nbs::similarityS(ct);
    rec.SM_terrestrial = nbs::similaritySM(ct);
    rec.S_lidar = nbs::similarityS(cl);
    rec.SM_lidar = nbs::similaritySM(cl);
    log::info("scan ", rec.index, " (", phase, ") at (", xy.x(), ", ", xy.y(), "): S_M terrestrial ", rec.SM_terrestrial,
              ", lidar ", rec.SM_lidar, ", path ", path, " m");
    R.scans.push_back(rec);
    visited.push_back(xy);
    if (progress) progress(R.scans.size(), static_cast<std::size_t>(P.total_scans));
  };
  std::uint64_t drive_scans = 0;
  // The LiDAR also sees while the robot drives (10 Hz in the field): one scan every
  // lidar_spacing_m of the leg, heading along it, integrated into the dynamic model.
  auto lidarAlong = [&](const std::vector<Eigen::Vector2i>& cells, const pk::Grid2D& grid) {
    if (!(P.lidar_spacing_m > 0) || cells.size() < 2) return;
    double since = 0;
    for (std::size_t k = 1; k + 1 < cells.size(); ++k) {
      since += (cells[k] - cells[k - 1]).cast<double>().norm() * grid.resolution;
      if (since < P.lidar_spacing_m) continue;
      since = 0;
      const Eigen::Vector2d xy = pk::cellCenter(grid, cells[k]);
      const Eigen::Vector2d d = (pk::cellCenter(grid, cells[k + 1]) - pk::cellCenter(grid, cells[k - 1]));
      const double yaw = std::atan2(d.y(), d.x());
      const auto pose = comb.lidar.sensorPose(xy.x(), xy.y(), yaw);
      ++drive_scans;
      const auto scan = sim::simulateScan(mesh, comb.lidar, pose, P.seed * 1000003ULL + 1000000ULL + 7 * drive_scans);
      dyn.integrateScan(pose, scan.points_world, lid_opt);
    }
  };
  auto moveTo = [&](const Eigen::Vector2d& target, const pk::Grid2D& grid) {
    const auto sp = pk::dijkstra(grid, freeCellNear(grid, cur));
    auto cells = pk::extractPath(grid, sp, freeCellNear(grid, target));
    if (cells.empty()) cells = {pk::cellOf(grid, cur), pk::cellOf(grid, target)};  // perfect placement
    path += legLength(cells, grid.resolution);
    legs.push_back(cells);
    lidarAlong(cells, grid);
    if ((target - cur).norm() > 1e-9) heading = (target - cur).normalized();
    cur = target;
  };
  auto origin3 = [&](const Eigen::Vector2d& xy) { return Eigen::Vector3d(xy.x(), xy.y(), tmodel.sensor_height_m); };

  // Initialisation (Sec. 3.4.1).
  if (P.strategy == Strategy::EssWithPk) {
    pk::PkConfig pc = P.plan.pk;
    pc.start_xy = start;
    pc.max_sps = std::min(P.pk_sps, P.total_scans);
    pc.scanner.sensor_height_m = P.sensor_height_m;
    const auto pkr = pk::runPkPhase(prior, pc);
    if (pkr.status != pk::PkStatus::Ok) throw std::runtime_error(std::string("PK phase failed: ") + pkr.message);
    std::vector<Eigen::Vector3d> origins;
    for (const auto& sp : pkr.sps) {
      moveTo(sp.xy, pkr.inflated);
      scanAt(sp.xy, "pk", sp.new_elements, 0.0);
      origins.push_back(origin3(sp.xy));
    }
    // The first static approximation: all PK SPs at once, after they are scanned (Sec. 3.4.3).
    nbs::estimateStaticScans(dyn.grid(), stat, origins, tmodel.min_range_m, tmodel.max_range_m, sopt);
  } else {
    scanAt(start, "start", 0, 0.0);
    if (P.strategy == Strategy::EssWithoutPk)
      nbs::estimateStaticScan(dyn.grid(), stat, origin3(start), tmodel.min_range_m, tmodel.max_range_m, sopt);
  }

  // Model division in the NBS phase (Sec. 3.4.7, variant 2): parts_x x parts_y parts of the hall,
  // processed one after another, starting with the part the robot stands in.
  const int parts_x = P.plan.pk.parts_x, parts_y = P.plan.pk.parts_y;
  const bool division = P.nbs_division && parts_x * parts_y > 1 && P.strategy != Strategy::Frontier;
  const Eigen::Vector3d lo = geo.origin, span = geo.size.cast<double>() * geo.resolution;
  auto partOf = [&](const Eigen::Vector2d& xy) {
    const int ix = std::clamp(static_cast<int>((xy.x() - lo.x()) / span.x() * parts_x), 0, parts_x - 1);
    const int iy = std::clamp(static_cast<int>((xy.y() - lo.y()) / span.y() * parts_y), 0, parts_y - 1);
    return iy * parts_x + ix;
  };
  auto partRegion = [&](int part) {
    const int ix = part % parts_x, iy = part / parts_x;
    const double w = span.x() / parts_x, h = span.y() / parts_y;
    return Eigen::Vector4d(lo.x() + ix * w, lo.y() + iy * h, lo.x() + (ix + 1) * w, lo.y() + (iy + 1) * h);
  };
  std::vector<std::uint8_t> parts_done(division ? static_cast<std::size_t>(parts_x * parts_y) : 0, 0);
  auto nearestOpenPart = [&]() {
    int best = -1;
    double bd = 1e300;
    for (std::size_t k = 0; k < parts_done.size(); ++k) {
      if (parts_done[k]) continue;
      const Eigen::Vector4d r = partRegion(static_cast<int>(k));
      const double d = (Eigen::Vector2d(0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3])) - cur).norm();
      if (d < bd) { bd = d; best = static_cast<int>(k); }
    }
    return best;
  };
  int current_part = division ? partOf(cur) : -1;

  // Next-Best-Scan (or the frontier baseline) until the scan budget is spent.
  bool returned = false;
  auto missionTime = [&] { return path / P.robot_speed_mps + static_cast<double>(R.scans.size()) * P.scan_duration_s; };
  while (static_cast<int>(R.scans.size()) < P.total_scans) {
    if (P.time_budget_s > 0 && missionTime() >= P.time_budget_s) {
      R.stop_reason = "time budget";
      break;
    }
    const pk::Grid2D trav = nbs::traversableGrid(dyn.grid(), P.nbs);
    const auto t0 = Clock::now();
    if (P.strategy == Strategy::Frontier) {
      Eigen::Vector2d goal;
      double pm = 0;
      std::string phase = "frontier";
      if (!nbs::frontierGoal(dyn.grid(), trav, cur, P.nbs, goal, pm)) {
        // No frontier left: go where no scan has been, the reachable cell farthest from all scans.
        const auto sp = pk::dijkstra(trav, freeCellNear(trav, cur));
        double best = -1;
        for (std::size_t c = 0; c < trav.cells.size(); ++c) {
          if (!std::isfinite(sp.dist[c])) continue;
          const auto xy = pk::cellCenter(trav, {static_cast<int>(c % trav.width), static_cast<int>(c / trav.width)});
          double dmin = 1e300;
          for (const auto& v : visited) dmin = std::min(dmin, (xy - v).norm());
          if (dmin > best) { best = dmin; goal = xy; }
        }
        if (best < P.nbs.min_distance_m) { R.stop_reason = "no frontier and no unscanned place left"; break; }
        phase = "revisit";
      }
      const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
      decisions.push_back(dt);
      moveTo(goal, trav);
      scanAt(goal, phase, 0, dt);
      continue;
    }
    const bool divided = division && !parts_done.empty() && current_part >= 0;
    const Eigen::Vector4d region = divided ? partRegion(current_part) : Eigen::Vector4d::Zero();
    std::unique_ptr<raycast::StateGrid> gm;
    if (P.gain_lidar_free) gm = std::make_unique<raycast::StateGrid>(nbs::gainModel(stat, dyn.grid()));
    const nbs::NbsDecision d = nbs::decideNextScan(gm ? *gm : stat, trav, cur, tmodel, P.nbs, rng,
                                                   divided ? &region : nullptr);
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    decisions.push_back(dt);
    if (!d.found && divided) {
      // Sec. 3.4.7, variant 2: this part is done; go on in the nearest unfinished part.
      parts_done[static_cast<std::size_t>(current_part)] = 1;
      const int next = nearestOpenPart();
      log::info("part ", current_part, " done (best gain below ", P.nbs.min_gain, ")",
                next >= 0 ? ", next part " + std::to_string(next) : std::string(", all parts done"));
      current_part = next;
      continue;
    }
    if (!d.found) {
      if (P.return_to_start && !returned && (cur - start).norm() > P.nbs.min_distance_m) {
        log::info("gain below ", P.nbs.min_gain, ": returning to the start and continuing from there (Sec. 3.4.6)");
        moveTo(start, trav);
        returned = true;
        R.returned_to_start_early = true;
        continue;
      }
      R.stop_reason = "best gain below min_gain";
      break;
    }
    moveTo(d.best.xy, trav);
    record_part = divided ? current_part : -1;
    scanAt(d.best.xy, "nbs", d.best.gain, dt);
    nbs::estimateStaticScan(dyn.grid(), stat, origin3(d.best.xy), tmodel.min_range_m, tmodel.max_range_m, sopt);
  }
  if (R.stop_reason.empty()) R.stop_reason = "scan budget reached";
  // Back to the start (Sec. 3.4.6).
  {
    const pk::Grid2D trav = nbs::traversableGrid(dyn.grid(), P.nbs);
    moveTo(start, trav);
  }
  R.path_length_m = path;
  R.mission_time_s = missionTime();
  double sum = 0;
  for (double x : decisions) sum += x;
  R.mean_decision_s = decisions.empty() ? 0.0 : sum / static_cast<double>(decisions.size());

  // Outputs.
  std::ostringstream sps, met;
  sps << "index,phase,x_m,y_m,path_m,gain,decision_s,scan_file,part\n";
  met << "scan,S_terrestrial,S_M_terrestrial,S_lidar,S_M_lidar,terrestrial_points,lidar_points\n";
  char buf[512];
  for (const auto& r : R.scans) {
    std::snprintf(buf, sizeof buf, "%d,%s,%.4f,%.4f,%.3f,%zu,%.4f,%s,%d\n", r.index, r.phase.c_str(), r.xy.x(), r.xy.y(),
                  r.path_m, r.gain, r.decision_s, r.scan_file.c_str(), r.part);
    sps << buf;
    std::snprintf(buf, sizeof buf, "%d,%.6f,%.6f,%.6f,%.6f,%zu,%zu\n", r.index, r.S_terrestrial, r.SM_terrestrial,
                  r.S_lidar, r.SM_lidar, r.terrestrial_points, r.lidar_points);
    met << buf;
  }
  io::writeFileAtomic(run_dir + "/sps.csv", sps.str());
  io::writeFileAtomic(run_dir + "/metrics.csv", met.str());
  writeTree(run_dir + "/dynamic.bt", dyn.grid());
  writeTree(run_dir + "/static.bt", stat);
  writeTree(run_dir + "/terrestrial.bt", ter.grid());
  const world::Grid2D proj = world::projectLayers(geo, truth.data(), static_cast<std::uint8_t>(raycast::VoxelState::Occupied), 0.1, 0.9);
  std::vector<Eigen::Vector2d> pts;
  for (const auto& r : R.scans) pts.push_back(r.xy);
  std::snprintf(buf, sizeof buf, "%s: %s, %zu scans, path %.1f m", fs::path(truth_dir).filename().c_str(),
                toString(P.strategy), R.scans.size(), R.path_length_m);
  drawMissionPath(run_dir + "/mission_path.png", proj, pts, legs, start, buf);
  std::vector<std::vector<double>> series(4);
  for (const auto& r : R.scans) {
    series[0].push_back(r.S_terrestrial);
    series[1].push_back(r.SM_terrestrial);
    series[2].push_back(r.S_lidar);
    series[3].push_back(r.SM_lidar);
  }
  drawSeriesPlot(run_dir + "/coverage.png", series, {"S terrestrial", "S_M terrestrial", "S LiDAR", "S_M LiDAR"},
                 "scan number", "similarity score", std::string(buf) + ": coverage (Fig. 4.13)");
  return R;
}

}  // namespace ess::pipeline
