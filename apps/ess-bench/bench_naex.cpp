#include "bench_naex.hpp"

#include "bench_check.hpp"

#include "ess/check_job/check_job.hpp"
#include "ess/check_job/check_report.hpp"
#include "ess/io/world_io.hpp"
#include "ess/naex_job/naex_job.hpp"
#include "ess/nodes/app.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ess/register_job/register_job.hpp"
#include "ess/world/disturb.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>

namespace fs = std::filesystem;

namespace ess::bench {
namespace {
const char* kCheckKeys[] = {"check.accuracy@0.005", "check.accuracy@0.01", "check.accuracy@0.02", "check.accuracy@0.05",
                            "check.sensitivity@0.005", "check.sensitivity@0.01", "check.sensitivity@0.02",
                            "check.sensitivity@0.05", "check.median_xy_error_m", "check.p90_xy_error_m",
                            "check.not_enough_data", "check.objects", "check.measured_voxels", "check.runtime_s"};

void copyCheck(const Json& from, const std::string& prefix, Json& to) {
  for (const char* k : kCheckKeys)
    if (const Json* v = jsonFind(from, k)) to[prefix + (k + 6)] = *v;
}
}  // namespace

Json benchNaex(const std::string& source_dir, const std::string& scratch_dir) {
  const std::string prior_dir = source_dir + "/datasets/worlds/factory";
  const std::string dir = scratch_dir + "/naex";
  fs::remove_all(dir);
  fs::create_directories(dir);
  world::DisturbConfig dc;
  dc.preset = world::DisturbPreset::Nine;
  dc.seed = 1;
  pipeline::disturbWorld(io::loadWorld(prior_dir), dc, dir + "/truth", true);
  const auto cp = checkjob::readCheckParams(source_dir + "/params/check.ini");
  Json j = Json::object();

  // Naex: the robot explores with its LiDAR, the check on its 2 cm map.
  {
    const auto P = nodes::readNodesParams(source_dir + "/params/experiments/naex_nine.ini");
    naexjob::NaexJobOptions o;
    o.prior_dir = prior_dir;
    o.truth_dir = dir + "/truth";
    o.out_dir = dir + "/naex";
    o.overwrite = true;
    // The check of the 2 cm LiDAR map with the map's resolution and the LiDAR's noise
    // (params/experiments/naex_check.ini); ESS's scans below with params/check.ini.
    const auto ncp = checkjob::readCheckParams(source_dir + "/params/experiments/naex_check.ini");
    const Json s = naexjob::runNaexJob(o, P, ncp, [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    for (const char* k : {"naex.path_m", "naex.sim_s", "naex.wall_s", "naex.explore_wall_s", "naex.check_wall_s", "naex.map_points",
                          "naex.points_mapped", "naex.scans_placed", "naex.goals", "naex.reached", "naex.failed", "naex.timeouts",
                          "naex.stuck", "naex.backups", "naex.switches", "naex.end_reason", "naex.returned", "naex.collisions",
                          "naex.max_path_m", "naex.max_time_s", "naex.localization_ate_xy_m", "naex.localization_ate_xy_max_m",
                          "naex.grid_unknown_cells"})
      if (const Json* v = jsonFind(s, k)) j[k] = *v;
    copyCheck(s, "naex.", j);
    // The run directory is kept for its pictures (bench/scratch/naex/naex: path.png, check/).
  }

  // ESS on the same world: the default offline mission, its registration, the check.
  {
    const auto cm = runCheckedOfflineMission(source_dir, prior_dir, dir + "/truth", dir + "/mission", dir + "/mission_check", cp);
    const auto& r = cm.check;
    j["ess_nine.scans"] = static_cast<unsigned long>(cm.scans);
    j["ess_nine.mission_s"] = cm.mission_s;
    j["ess_nine.registration_s"] = cm.registration_s;
    j["ess_nine.check_s"] = cm.check_s;
    j["ess_nine.wall_s"] = cm.mission_s + cm.registration_s + cm.check_s;
    copyCheck(checkjob::summaryJson(r), "ess_nine.", j);
    fs::remove_all(dir + "/mission/scans");  // the large part; the report stays
  }
  return j;
}

}  // namespace ess::bench
