#include "ess/pipeline/pk_plan.hpp"

#include "ess/common/error.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/pictures.hpp"

#include <octomap/OcTree.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::pipeline {

PriorModel loadPrior(const std::string& path, double resolution_m) {
  PriorModel m;
  m.source = path;
  if (fs::is_directory(path)) {
    const auto w = io::loadWorld(path);
    const auto scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
    world::VoxelGrid g(world::checkedCovering(scene.bounds(), resolution_m, "[pk] resolution_m"));
    world::voxelizeSurface(scene.combinedMesh(), g);
    m.grid = std::make_unique<raycast::StateGrid>(raycast::StateGrid::fromVoxelGrid(g, raycast::VoxelState::Free));
    m.start_xy = w.hall.start_xy;
    m.has_start = true;
    return m;
  }
  if (path.size() < 3 || path.substr(path.size() - 3) != ".bt")
    throw IoError(path + ": expected a world directory or an OctoMap .bt file");
  if (!fs::is_regular_file(path)) throw IoError(path + ": not found");
  octomap::OcTree tree(resolution_m);
  if (!tree.readBinary(path)) throw ParseError(path, 0, "not a readable OctoMap binary tree");
  if (tree.size() == 0) throw ParseError(path, 0, "the OctoMap tree is empty");
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  world::Aabb b;
  const double half = 0.5 * tree.getResolution();
  b.extend(Eigen::Vector3d(x0 + half, y0 + half, z0 + half));
  b.extend(Eigen::Vector3d(x1 - half, y1 - half, z1 - half));
  const auto geo = world::checkedCovering(b, tree.getResolution(), path + ": the OctoMap's resolution");
  // A prior model's free space is implied: what the tree does not mark occupied is free.
  auto states = raycast::StateGrid::fromOctree(tree, geo);
  for (auto& v : states.data())
    if (v != static_cast<std::uint8_t>(raycast::VoxelState::Occupied)) v = static_cast<std::uint8_t>(raycast::VoxelState::Free);
  m.grid = std::make_unique<raycast::StateGrid>(std::move(states));
  return m;
}

const std::vector<std::string>& planOutputs() {
  static const std::vector<std::string> k = {"sps.csv", "sps.json", "paths.csv", "candidates.csv", "visibility.ply",
                                             "pk_output.png", "pk_candidates.png", "pk_visibility_3d.png", "summary.json"};
  return k;
}

namespace {

const char* modeName(pk::VisibilityMode v) {
  return v == pk::VisibilityMode::TwoD ? "2d" : v == pk::VisibilityMode::ThreeDForward ? "3d_forward" : "3d_exact";
}

}  // namespace

Json runPlan(const PriorModel& prior, const PlanParams& params, const std::string& run_dir, const ProgressFn& progress,
             const std::string& summary_file) {
  pk::PkConfig cfg = params.pk;
  if (!params.start_from_params && prior.has_start) cfg.start_xy = prior.start_xy;
  const auto t0 = std::chrono::steady_clock::now();
  const pk::PkResult r = pk::runPkPhase(*prior.grid, cfg, progress);
  const double runtime = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Json s = Json::object();
  const std::string summary_path = summary_file.empty() ? run_dir + "/summary.json" : summary_file;
  if (fs::exists(summary_path)) {
    try { s = Json::parse(io::readFile(summary_path)); } catch (...) { s = Json::object(); }
  }
  s["pk.status"] = pk::toString(r.status);
  s["pk.message"] = r.message;
  s["pk.prior"] = prior.source;
  s["pk.visibility"] = modeName(cfg.visibility);
  s["pk.runtime_s"] = runtime;
  s["pk.num_candidates"] = static_cast<unsigned long>(r.candidates.size());
  s["pk.num_sps"] = static_cast<unsigned long>(r.sps.size());
  s["pk.universe"] = static_cast<unsigned long>(r.universe);
  s["pk.predicted_coverage"] = r.predicted_coverage;
  s["pk.path_length_greedy_m"] = r.path_length_greedy_m;
  s["pk.path_length_2opt_m"] = r.path_length_2opt_m;
  if (r.status != pk::PkStatus::Ok) {
    io::writeFileAtomic(summary_path, s.dump(2) + "\n");
    return s;
  }

  // Ordered SPs.
  std::vector<io::SpsRow> rows;
  Json sps = Json::array();
  char buf[256];
  for (const auto& sp : r.sps) {
    io::SpsRow row;
    row.index = sp.order + 1;
    row.phase = "pk";
    row.xy = sp.xy;
    row.gain = sp.new_elements;
    row.selection_rank = sp.selection_rank + 1;
    row.cumulative_coverage = sp.cumulative_coverage;
    row.is_start = r.candidates[sp.candidate].is_start;
    rows.push_back(row);
    Json j = Json::object();
    j["order"] = sp.order + 1;
    j["x_m"] = sp.xy.x();
    j["y_m"] = sp.xy.y();
    j["selection_rank"] = sp.selection_rank + 1;
    j["predicted_new"] = static_cast<unsigned long>(sp.new_elements);
    j["cumulative_coverage"] = sp.cumulative_coverage;
    j["is_start"] = r.candidates[sp.candidate].is_start;
    sps.push_back(j);
  }
  io::writeSpsCsv(run_dir + "/sps.csv", rows);
  Json doc = Json::object();
  doc["format"] = "ess-pk-sps/1";
  doc["sps"] = sps;
  doc["path_length_greedy_m"] = r.path_length_greedy_m;
  doc["path_length_2opt_m"] = r.path_length_2opt_m;
  Json og = Json::array(), o2 = Json::array();
  for (int k : r.order_greedy) og.push_back(k + 1);
  for (int k : r.order_2opt) o2.push_back(k + 1);
  doc["order_greedy_by_selection_rank"] = og;
  doc["order_2opt_by_selection_rank"] = o2;
  io::writeFileAtomic(run_dir + "/sps.json", doc.dump(2) + "\n");

  // Paths between consecutive SPs, cell centres.
  std::ostringstream path;
  path << "segment,from_order,to_order,x_m,y_m\n";
  for (std::size_t k = 0; k < r.path_cells.size(); ++k)
    for (const auto& c : r.path_cells[k]) {
      const auto p = pk::cellCenter(r.inflated, c);
      std::snprintf(buf, sizeof buf, "%zu,%zu,%zu,%.3f,%.3f\n", k + 1, k + 1, k + 2, p.x(), p.y());
      path << buf;
    }
  io::writeFileAtomic(run_dir + "/paths.csv", path.str());

  // Candidates with their visibility counts.
  std::ostringstream cand;
  cand << "index,x_m,y_m,part,is_start,visible\n";
  for (std::size_t i = 0; i < r.candidates.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%zu,%.4f,%.4f,%d,%s,%zu\n", i, r.candidates[i].xy.x(), r.candidates[i].xy.y(),
                  r.candidates[i].part, r.candidates[i].is_start ? "yes" : "no", r.visibility[i].count());
    cand << buf;
  }
  io::writeFileAtomic(run_dir + "/candidates.csv", cand.str());

  // Visibility sets of the SPs as a labelled cloud (label = SP order, first SP seeing it).
  const auto& geo = prior.grid->geometry();
  world::LabeledCloud vis;
  pk::BitSet scanned2d(r.projection.cells.size());
  const bool is3d = cfg.visibility != pk::VisibilityMode::TwoD;
  std::unique_ptr<pk::OccupiedIndex> index;
  if (is3d) index = std::make_unique<pk::OccupiedIndex>(*prior.grid, cfg.count_z_min_m, cfg.count_z_max_m);
  pk::BitSet done(r.universe);
  for (const auto& sp : r.sps) {
    for (auto e : r.visibility[sp.candidate].members()) {
      if (done.test(e)) continue;
      done.set(e);
      if (is3d) {
        vis.points.push_back(geo.center(index->voxel(e)).cast<float>());
      } else {
        const auto c = pk::cellCenter(r.projection, {static_cast<int>(e % r.projection.width), static_cast<int>(e / r.projection.width)});
        vis.points.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()), 0.f);
      }
      vis.labels.push_back(sp.order + 1);
    }
  }
  io::writeCloudPly(run_dir + "/visibility.ply", vis);

  // Pictures. Free space in the 2D picture is what the SPs' 2D rays visit; occupied cells are
  // scanned when any counted voxel of their column is seen (3D) or the 2D ray reached them.
  {
    const auto table = pk::buildRayTable(cfg.circle, static_cast<int>(std::lround(cfg.scanner.max_range_m / r.projection.resolution)),
                                         cfg.circle_res_deg);
    for (const auto& sp : r.sps)
      scanned2d.unite(pk::visibility2D(r.projection, table, r.candidates[sp.candidate].cell,
                                       cfg.scanner.min_range_m / r.projection.resolution));
    if (is3d) {
      pk::BitSet occ_seen(r.projection.cells.size());
      for (auto e : r.covered.members()) {
        const auto& v = index->voxel(e);
        occ_seen.set(static_cast<std::size_t>(v.y()) * r.projection.width + v.x());
      }
      pk::BitSet merged(r.projection.cells.size());
      for (std::size_t j = 0; j < merged.universe(); ++j)
        if (r.projection.cells[j] ? occ_seen.test(j) : scanned2d.test(j)) merged.set(j);
      scanned2d = merged;
    }
  }
  const std::string name = fs::path(prior.source).filename().string();
  std::snprintf(buf, sizeof buf, "%s: PK phase, %zu SPs (%s), predicted coverage %.1f %%, path %.1f m", name.c_str(),
                r.sps.size(), modeName(cfg.visibility), 100.0 * r.predicted_coverage, r.path_length_2opt_m);
  drawPkOutput(run_dir + "/pk_output.png", r, scanned2d, buf);
  std::snprintf(buf, sizeof buf, "%s: %zu scanning-position candidates (step %.2f m), inflation %.2f m", name.c_str(),
                r.candidates.size(), cfg.candidate_step_m, cfg.robot_radius_m + cfg.inflation_margin_m);
  drawCandidates(run_dir + "/pk_candidates.png", r, buf);
  if (is3d) {
    std::snprintf(buf, sizeof buf, "%s: 3D visibility of the %zu SPs (colour: first SP in path order that sees it)",
                  name.c_str(), r.sps.size());
    drawVisibility3D(run_dir + "/pk_visibility_3d.png", geo, *index, r, buf);
  }
  io::writeFileAtomic(summary_path, s.dump(2) + "\n");
  return s;
}

}  // namespace ess::pipeline
