// ess-offline: one ESS (or frontier) scanning mission without the robot (thesis Sec. 4.2).
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/common/progress.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/params_file.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/sweep.hpp"
#include "usage.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

int sweepMain(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help", "merge"}, {"out", "jobs", "run", "write-tasks", "slurm"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  const int jobs = static_cast<int>(a.integer("jobs", 1));
  if (a.positional().size() != 1 || !a.has("out") || jobs < 1) throw ess::UsageError("sweep: expected one MATRIX.ini, --out DIR and --jobs >= 1");
  const std::string m = a.positional()[0], out = a.get("out", "");
  std::filesystem::create_directories(out), ess::log::setFile(out + "/sweep.log");
  if (a.has("write-tasks"))
    return std::printf("sweep: %zu tasks in %s\n", ess::pipeline::writeSweepTasks(m, out, a.get("write-tasks", ""), a.get("slurm", "")),
                       a.get("write-tasks", "").c_str()), 0;
  if (a.has("run"))
    return std::printf("sweep: run %s %s\n", a.get("run", "").c_str(), ess::pipeline::runSweepRun(m, out, a.get("run", "")) ? "done" : "was done before"), 0;
  const auto s = a.flag("merge") ? ess::pipeline::mergeSweep(m, out)
                                 : ess::pipeline::runSweep(m, out, [](std::size_t d, std::size_t t, const std::string& id) {
                                     ess::log::info("sweep: ", d, "/", t, " ", id);
                                   }, jobs);
  std::printf("sweep: %zu runs (%zu now, %zu done before); %s, %s\n", s.runs, s.done, s.skipped, s.csv.c_str(),
              s.markdown.c_str());
  for (const auto& [world, w] : s.wall_by_world)
    std::printf("sweep: %s: %d missions, %.1f s of wall time, %.1f s each on average\n", world.c_str(), w.second, w.first,
                w.first / w.second);
  return 0;
}

int main(int argc, char** argv) {
  ess::io::useHugePageMalloc(argv);
  try {
    if (argc >= 2 && std::string(argv[1]) == "sweep") return sweepMain(argc, argv);
    ess::Args a(argc, argv, 1, {"help", "force", "resume", "print-params"}, {"out", "params", "strategy", "scans", "summary"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("ess.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::pipeline::EssParams>(params_file); return 0; }
    if (a.positional().size() != 2) throw ess::UsageError("expected PRIOR_WORLD and TRUTH_WORLD");
    if (!a.has("out")) throw ess::UsageError("--out RUN_DIR is required");
    const std::string out = a.get("out", "");
    auto params = ess::pipeline::readOfflineParams(params_file);
    if (a.has("strategy")) {
      try { params.mission.strategy = ess::pipeline::parseStrategy(a.get("strategy", "")); }
      catch (const std::invalid_argument& e) { throw ess::UsageError(e.what()); }
    }
    if (a.has("scans")) {
      params.mission.total_scans = static_cast<int>(a.integer("scans", 25));
      if (params.mission.total_scans < 1) throw ess::UsageError("--scans must be >= 1");
    }
    namespace fs = std::filesystem;
    ess::io::refuseOutputOverInputs(out, {a.positional()[0], a.positional()[1]});
    ess::pipeline::prepareOfflineRunDir(out, a.flag("force"), a.flag("resume"));
    fs::create_directories(out);
    ess::log::setFile(out + "/offline.log");
    ess::ProgressBar bar("scans");
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = ess::pipeline::runOffline(a.positional()[0], a.positional()[1], params, out, bar.fn());
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ess::Json s = ess::Json::object();
    const std::string sp = a.get("summary", "");
    if (!sp.empty() && fs::exists(sp)) s = ess::Json::parse(ess::io::readFile(sp));
    s["nbs.strategy"] = ess::pipeline::toString(params.mission.strategy);
    s["nbs.num_scans"] = static_cast<unsigned long>(r.scans.size());
    s["nbs.path_length_m"] = r.path_length_m;
    s["nbs.mean_decision_s"] = r.mean_decision_s;
    s["nbs.stop_reason"] = r.stop_reason;
    s["nbs.mission_time_s"] = r.mission_time_s;
    s["nbs.returned_to_start_early"] = r.returned_to_start_early;
    s["nbs.runtime_s"] = secs;
    s.update(ess::pipeline::profileJson(r.profile));
    if (!r.scans.empty()) {
      s["coverage.S_M_terrestrial"] = r.scans.back().SM_terrestrial;
      s["coverage.S_M_lidar"] = r.scans.back().SM_lidar;
      s["coverage.S_terrestrial"] = r.scans.back().S_terrestrial;
      s["coverage.S_lidar"] = r.scans.back().S_lidar;
    }
    // --summary FILE first, RUN_DIR/summary.json last (it marks the mission done): a failure
    // leaves the mission not done, and says so.
    auto writeSummary = [&](const std::string& path) {
      try {
        ess::io::writeFileAtomic(path, s.dump(2) + "\n");
      } catch (const std::exception& e) {
        throw ess::IoError(std::string("cannot write the summary: ") + e.what() + "; the mission's scans and models are in " +
                           out + ", which is not marked done (rerun with --force)");
      }
    };
    if (!sp.empty()) writeSummary(sp);
    writeSummary(out + "/summary.json");
    ess::pipeline::markOfflineDone(out);
    std::printf("mission (%s): %zu scans, path %.1f m, S_M terrestrial %.3f, LiDAR %.3f; results in %s\n",
                ess::pipeline::toString(params.mission.strategy), r.scans.size(), r.path_length_m,
                r.scans.empty() ? 0.0 : r.scans.back().SM_terrestrial, r.scans.empty() ? 0.0 : r.scans.back().SM_lidar,
                out.c_str());
    return 0;
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-offline: %s\n(run 'ess-offline --help' for usage)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-offline: error: %s\n", e.what());
    return 1;
  }
}
