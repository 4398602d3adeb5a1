#include "ess/pipeline/offline.hpp"

#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/offline_robot.hpp"
#include "ess/pipeline/pictures.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace ess::pipeline {

sim::AngComb offlineScanners(const OfflineParams& P) {
  sim::AngComb comb;
  comb.index = -1;
  comb.terrestrial = sim::terrestrialSpec(P.sensors);
  comb.lidar = sim::lidarSpec(P.sensors);
  return comb;
}

mission::MissionConfig missionConfigOf(const OfflineParams& P, const sim::AngComb& comb) {
  mission::MissionConfig c = P.mission;
  c.terrestrial = comb.terrestrial.model;
  c.lidar.max_range_m = comb.lidar.model.max_range_m;
  return c;
}

namespace {

raycast::StateGrid voxelized(const world::Scene& scene, const world::GridGeometry& geo) {
  world::VoxelGrid g(geo);
  world::voxelizeSurface(scene.combinedMesh(), g);
  return raycast::StateGrid::fromVoxelGrid(g, raycast::VoxelState::Free);
}

// The scoring truth: the surface voxels occupied, and the voxels a face only touches on their
// boundary (the voxel below a wall lying on a voxel face) unknown, so that S and S_M leave them
// out: a return from such a face lands on either side by rounding and range noise alone, and
// without this every return from the hall's east and north walls and its roof counted in M_f.
raycast::StateGrid voxelizedTruth(const world::Scene& scene, const world::GridGeometry& geo) {
  const world::Mesh mesh = scene.combinedMesh();
  world::VoxelGrid g(geo);
  world::voxelizeSurface(mesh, g, 1);
  world::markBoundaryTouches(mesh, g, 2);
  raycast::StateGrid s(geo, raycast::VoxelState::Free);
  auto& dst = s.data();
  const auto& src = g.data();
  for (std::size_t i = 0; i < src.size(); ++i)
    if (src[i] == 1) dst[i] = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
    else if (src[i] == 2) dst[i] = static_cast<std::uint8_t>(raycast::VoxelState::Unknown);
  return s;
}

void writeTree(const std::string& path, const raycast::StateGrid& grid) {
  const auto tree = raycast::toOctree(grid);
  if (!tree->writeBinary(path)) throw IoError(path + ": cannot write OctoMap file");
}

// Seconds of the steady clock since the mission began: the decision durations.
mission::MissionCore::Stopwatch steadyStopwatch() {
  const auto t0 = std::chrono::steady_clock::now();
  return [t0] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
}

std::string saveScan(const std::string& run_dir, const OfflineRobot::SpScans& s) {
  const std::string name = offlineScanName(static_cast<std::uint64_t>(s.record.index));
  if (s.reused) return name;  // read back from this very file (resume)
  io::Scan f = s.file;
  f.meta["phase"] = s.record.phase;
  // The truth first: a scan file without its truth would be a scan a resume cannot use.
  io::writeScanTruth(io::truthPathOf(run_dir + "/" + name), s.truth);
  io::writeScan(run_dir + "/" + name, f);
  return name;
}

// sps.csv (the one schema, io::SpsRow) and metrics.csv (the scores after every scan).
void writeCsvs(const std::string& run_dir, const std::vector<ScanRecord>& scans) {
  std::vector<io::SpsRow> sps;
  std::ostringstream met;
  met << "scan,S_terrestrial,S_M_terrestrial,S_lidar,S_M_lidar,terrestrial_points,lidar_points,H_o_terrestrial,"
         "M_f_terrestrial,G_o\n";
  char buf[512];
  for (const auto& r : scans) {
    io::SpsRow row;
    row.index = r.index;
    row.phase = r.phase;
    row.xy = r.xy;
    row.path_m = r.path_m;
    row.gain = r.gain;
    row.decision_s = r.decision_s;
    row.scan_file = r.scan_file;
    row.part = r.part;
    sps.push_back(row);
    std::snprintf(buf, sizeof buf, "%d,%.6f,%.6f,%.6f,%.6f,%zu,%zu,%llu,%llu,%llu\n", r.index, r.S_terrestrial,
                  r.SM_terrestrial, r.S_lidar, r.SM_lidar, r.terrestrial_points, r.lidar_points,
                  static_cast<unsigned long long>(r.H_o_terrestrial), static_cast<unsigned long long>(r.M_f_terrestrial),
                  static_cast<unsigned long long>(r.G_o));
    met << buf;
  }
  io::writeSpsCsv(run_dir + "/sps.csv", sps);
  io::writeFileAtomic(run_dir + "/metrics.csv", met.str());
}

// RUN_DIR/mission.status: key = value lines (state, pid, started, reason).
const char* const kStatus = "mission.status";

void writeStatus(const std::string& run_dir, const std::string& state, const std::string& reason = "") {
  char started[32];
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(started, sizeof started, "%Y-%m-%dT%H:%M:%SZ", &tm);
  std::string s = "# ess-offline: the state of the mission in this directory\nstate = " + state +
                  "\npid = " + std::to_string(::getpid()) + "\nsince = " + started + "\n";
  if (!reason.empty()) {
    std::string one_line = reason;
    std::replace(one_line.begin(), one_line.end(), '\n', ' ');
    s += "reason = " + one_line + "\n";
  }
  io::writeFileAtomic(run_dir + "/" + kStatus, s);
}

std::map<std::string, std::string> readStatus(const std::string& run_dir) {
  std::map<std::string, std::string> kv;
  std::error_code ec;
  if (!fs::is_regular_file(run_dir + "/" + kStatus, ec)) return kv;
  std::istringstream in(io::readFile(run_dir + "/" + kStatus));
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find(" = ");
    if (!line.empty() && line[0] != '#' && eq != std::string::npos) kv[line.substr(0, eq)] = line.substr(eq + 3);
  }
  return kv;
}

std::size_t scansIn(const std::string& run_dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (fs::directory_iterator it(run_dir + "/scans", ec), end; !ec && it != end; it.increment(ec))
    n += it->path().extension() == ".pcd";
  return n;
}

// The mission path over the truth's projection and the coverage curves (Fig. 4.13).
void drawPictures(const std::string& run_dir, const OfflineWorlds& w, const OfflineResult& R,
                  const std::vector<std::vector<Eigen::Vector2i>>& legs, const std::string& title) {
  const world::Grid2D proj =
      world::projectLayers(w.geometry, w.truth.data(), static_cast<std::uint8_t>(raycast::VoxelState::Occupied), 0.1, 0.9);
  std::vector<Eigen::Vector2d> pts;
  for (const auto& r : R.scans) pts.push_back(r.xy);
  drawMissionPath(run_dir + "/mission_path.png", proj, pts, legs, w.start_xy, title);
  std::vector<std::vector<double>> series(4);
  for (const auto& r : R.scans) {
    series[0].push_back(r.S_terrestrial);
    series[1].push_back(r.SM_terrestrial);
    series[2].push_back(r.S_lidar);
    series[3].push_back(r.SM_lidar);
  }
  drawSeriesPlot(run_dir + "/coverage.png", series, {"S terrestrial", "S_M terrestrial", "S LiDAR", "S_M LiDAR"},
                 "scan number", "similarity score", title + ": coverage (Fig. 4.13)");
}

}  // namespace

OfflineWorlds loadOfflineWorlds(const std::string& prior_dir, const std::string& truth_dir, double resolution_m) {
  // Ground truth: the mesh the scanners see and its voxel model; the prior on the same grid.
  const auto tw = io::loadWorld(truth_dir);
  const auto truth_scene = world::buildScene(tw.hall, tw.layout, tw.templates, tw.layout_path);
  const world::GridGeometry geo = world::checkedCovering(truth_scene.bounds(), resolution_m, "[pk] resolution_m");
  const auto pw = io::loadWorld(prior_dir);
  const auto prior_scene = world::buildScene(pw.hall, pw.layout, pw.templates, pw.layout_path);
  return OfflineWorlds{sim::MeshScene::fromScene(truth_scene), geo, voxelizedTruth(truth_scene, geo),
                       voxelized(prior_scene, geo), pw.hall.start_xy};
}

Json profileJson(const MissionProfile& p) {
  Json j = Json::object();
  j["profile.setup_s"] = p.setup_s;
  j["profile.simulation_s"] = p.simulation_s;
  j["profile.integration_s"] = p.integration_s;
  j["profile.static_estimate_s"] = p.static_s;
  j["profile.gain_s"] = p.gain_s;
  j["profile.scoring_s"] = p.scoring_s;
  j["profile.outputs_s"] = p.outputs_s;
  j["profile.total_s"] = p.total_s;
  return j;
}

namespace {
// The mission itself (runOffline around it keeps mission.status).
OfflineResult runMission(const std::string& prior_dir, const std::string& truth_dir, const OfflineParams& P,
                         const std::string& run_dir, const std::function<void(std::size_t, std::size_t)>& progress);
}  // namespace

const std::vector<std::string>& offlineOutputs() {
  static const std::vector<std::string> k = {"scans", "sps.csv", "metrics.csv", "dynamic.bt", "static.bt", "terrestrial.bt",
                                             "mission_path.png", "coverage.png", "summary.json", kStatus};
  return k;
}

void prepareOfflineRunDir(const std::string& run_dir, bool force, bool resume) {
  const auto st = readStatus(run_dir);
  const std::string state = st.count("state") ? st.at("state") : "";
  if (state == "running" && st.count("pid")) {
    const pid_t pid = static_cast<pid_t>(std::atol(st.at("pid").c_str()));
    if (pid > 0 && pid != ::getpid() && ::kill(pid, 0) == 0)
      throw IoError(run_dir + ": a mission is running there (ess-offline pid " + st.at("pid") + ", since " +
                    (st.count("since") ? st.at("since") : "?") + ")");
  }
  const bool finished = fs::exists(run_dir + "/summary.json") && (state.empty() || state == "done");
  const std::size_t scans = scansIn(run_dir);
  const bool interrupted = !finished && ((!state.empty() && state != "done") || scans > 0 || fs::exists(run_dir + "/sps.csv"));
  if (!force && finished) throw IoError(run_dir + ": holds a previous mission (use --force to overwrite)");
  if (resume && !force) {
    // Everything but the scans is computed again; a scan file whose writer was killed (its
    // temporary name) is removed, a complete one is read back by the mission (OfflineRobot).
    for (const auto& name : offlineOutputs()) {
      std::error_code ec;
      if (name != "scans") fs::remove_all(run_dir + "/" + name, ec);
    }
    std::error_code ec;
    for (fs::directory_iterator it(run_dir + "/scans", ec), end; !ec && it != end; it.increment(ec))
      if (it->path().filename().string().find(".tmp") != std::string::npos) fs::remove(it->path(), ec);
    return;
  }
  if (!force && interrupted)
    throw IoError(run_dir + ": holds an interrupted mission (" + std::to_string(scans) + " scans, no summary" +
                  (state.empty() ? std::string() : "; " + std::string(kStatus) + ": " + state +
                                                       (st.count("since") ? " since " + st.at("since") : std::string()) +
                                                       (st.count("reason") ? ", " + st.at("reason") : std::string())) +
                  "): use --resume to go on from its saved scans, or --force to start it again from scan 1");
  if (force)
    for (const auto& name : offlineOutputs()) {
      std::error_code ec;
      fs::remove_all(run_dir + "/" + name, ec);
      if (ec) throw IoError(run_dir + "/" + name + ": cannot remove the previous mission's output: " + ec.message());
    }
}

void markOfflineDone(const std::string& run_dir) { writeStatus(run_dir, "done"); }

OfflineResult runOffline(const std::string& prior_dir, const std::string& truth_dir, const OfflineParams& P,
                         const std::string& run_dir, const std::function<void(std::size_t, std::size_t)>& progress) {
  fs::create_directories(run_dir + "/scans");
  writeStatus(run_dir, "running");
  try {
    return runMission(prior_dir, truth_dir, P, run_dir, progress);
  } catch (const std::exception& e) {
    try { writeStatus(run_dir, "failed", e.what()); } catch (const std::exception&) {}  // a full disk: stays "running"
    throw;
  }
}

namespace {

OfflineResult runMission(const std::string& prior_dir, const std::string& truth_dir, const OfflineParams& P,
                         const std::string& run_dir, const std::function<void(std::size_t, std::size_t)>& progress) {
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  const auto t_start = Clock::now();
  const OfflineWorlds w = loadOfflineWorlds(prior_dir, truth_dir, P.resolution_m);
  const sim::AngComb comb = offlineScanners(P);
  mission::MissionCore core(w.prior, w.start_xy, missionConfigOf(P, comb), steadyStopwatch());
  MissionProfile prof;
  prof.setup_s = since(t_start);
  double outputs_s = 0;
  OfflineRobot robot(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m, P.pose_error);
  // Scans of an interrupted run that prepareOfflineRunDir(..., resume) kept are read back.
  if (P.save_scans) robot.reuseScansFrom(run_dir + "/scans");
  robot.keepFiles(P.save_scans);  // not saved: no file grids (the same returns, models and scores)

  // The mission: the core decides, the simulated robot drives and scans.
  OfflineResult R;
  std::vector<std::vector<Eigen::Vector2i>> legs;  // for the picture
  for (;;) {
    const auto t_next = Clock::now();
    const mission::Action a = core.next();
    prof.gain_s += since(t_next);
    for (const auto& note : a.notes) log::info(note);
    if (a.kind == mission::Action::Kind::Done) break;
    if (a.kind != mission::Action::Kind::ScanHere) {
      legs.push_back(a.path.cells);
      robot.drive(a, core);
      continue;
    }
    auto s = robot.scan(a, core);
    ScanRecord& rec = s.record;
    if (P.save_scans) {
      const auto t_save = Clock::now();
      rec.scan_file = saveScan(run_dir, s);
      outputs_s += since(t_save);
    }
    log::info("scan ", rec.index, " (", rec.phase, ") at (", rec.xy.x(), ", ", rec.xy.y(), "): S_M terrestrial ",
              rec.SM_terrestrial, ", lidar ", rec.SM_lidar, ", path ", rec.path_m, " m");
    R.scans.push_back(rec);
    if (progress) progress(R.scans.size(), static_cast<std::size_t>(P.mission.total_scans));
  }
  R.stop_reason = core.stopReason();
  R.returned_to_start_early = core.returnedToStartEarly();
  R.path_length_m = core.pathLength();
  R.mission_time_s = core.missionTime();
  double sum = 0;
  for (double x : core.decisionTimes()) sum += x;
  R.mean_decision_s = core.decisionTimes().empty() ? 0.0 : sum / static_cast<double>(core.decisionTimes().size());

  // Outputs.
  const auto t_out = Clock::now();
  writeCsvs(run_dir, R.scans);
  writeTree(run_dir + "/dynamic.bt", core.dynamicModel());
  writeTree(run_dir + "/static.bt", core.staticModel());
  writeTree(run_dir + "/terrestrial.bt", robot.terrestrialModel());
  char title[512];
  std::snprintf(title, sizeof title, "%s: %s, %zu scans, path %.1f m", fs::path(truth_dir).filename().c_str(),
                toString(P.mission.strategy), R.scans.size(), R.path_length_m);
  drawPictures(run_dir, w, R, legs, title);
  const MissionProfile& rp = robot.profile();
  prof.simulation_s = rp.simulation_s;
  prof.integration_s = rp.integration_s;
  prof.static_s = rp.static_s;
  prof.scoring_s = rp.scoring_s;
  prof.outputs_s = outputs_s + since(t_out);
  prof.total_s = since(t_start);
  R.profile = prof;
  return R;
}

}  // namespace

}  // namespace ess::pipeline
