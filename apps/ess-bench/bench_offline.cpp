#include "bench_offline.hpp"

#include "ess/io/fs.hpp"
#include "ess/pipeline/sweep.hpp"

#include <chrono>
#include <filesystem>
#include <stdexcept>

namespace fs = std::filesystem;

namespace ess::bench {

Json benchOfflineMission(const std::string& source_dir, const std::string& scratch_dir) {
  const std::string matrix = source_dir + "/params/experiments/sec_4_2_3.ini";
  const std::string id = "factory_medium_comb0_h1.0_s1_pk15";
  const std::string out = scratch_dir + "/offline_mission";
  std::error_code ec;
  fs::remove_all(out, ec);
  // The truth world first (disturbing the factory is the sweep's, shared by its runs), then the
  // mission alone on the clock.
  const auto t0 = std::chrono::steady_clock::now();
  if (!pipeline::runSweepRun(matrix, out, id)) throw std::runtime_error("benchOfflineMission: the run did not run");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Json s = Json::parse(io::readFile(out + "/" + id + "/summary.json"));
  Json j = Json::object();
  j["offline_mission.run"] = id;
  j["offline_mission.seconds"] = s.at("profile.total_s");
  j["offline_mission.wall_with_truth_world_s"] = wall;
  for (const char* k : {"setup_s", "simulation_s", "integration_s", "static_estimate_s", "gain_s", "scoring_s", "outputs_s"})
    j[std::string("offline_mission.profile.") + k] = s.at(std::string("profile.") + k);
  j["offline_mission.num_scans"] = s.at("nbs.num_scans");
  j["offline_mission.path_length_m"] = s.at("nbs.path_length_m");
  j["offline_mission.S_M_terrestrial"] = s.at("coverage.S_M_terrestrial");
  j["offline_mission.target_seconds"] = 30.0;
  fs::remove_all(out, ec);
  return j;
}

}  // namespace ess::bench
