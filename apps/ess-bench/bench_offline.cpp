#include "bench_offline.hpp"

#include "ess/io/fs.hpp"
#include "ess/pipeline/sweep.hpp"

#include <sys/resource.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace ess::bench {

namespace {
// User + system CPU seconds of this process so far.
double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto sec = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return sec(u.ru_utime) + sec(u.ru_stime);
}
// The machine's 1-minute load average (/proc/loadavg; -1 where it does not read).
double loadAverage() {
  std::ifstream in("/proc/loadavg");
  double l = -1;
  in >> l;
  return in ? l : -1.0;
}
}  // namespace

Json benchOfflineMission(const std::string& source_dir, const std::string& scratch_dir) {
  const std::string matrix = source_dir + "/params/experiments/sec_4_2_3.ini";
  const std::string id = "factory_medium_comb0_h1.0_s1_pk15";
  const std::string out = scratch_dir + "/offline_mission";
  std::error_code ec;
  fs::remove_all(out, ec);
  // The truth world first (disturbing the factory is the sweep's, shared by its runs), then the
  // mission alone on the clock.
  const double load0 = loadAverage(), cpu0 = cpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  if (!pipeline::runSweepRun(matrix, out, id)) throw std::runtime_error("benchOfflineMission: the run did not run");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = cpuSeconds() - cpu0, load1 = loadAverage();
  const Json s = Json::parse(io::readFile(out + "/" + id + "/summary.json"));
  Json j = Json::object();
  j["offline_mission.run"] = id;
  j["offline_mission.seconds"] = s.at("profile.total_s");
  j["offline_mission.wall_with_truth_world_s"] = wall;
  // The mission runs on one core: its CPU time is the figure a shared machine does not inflate
  // as much as the wall time (the profile's seconds are wall time); the load says how shared.
  j["offline_mission.cpu_s_with_truth_world"] = cpu;
  j["offline_mission.load_average_before"] = load0;
  j["offline_mission.load_average_after"] = load1;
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
