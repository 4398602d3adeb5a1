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

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-offline PRIOR_WORLD TRUTH_WORLD --out RUN_DIR [--params FILE]
                   [--strategy ess_pk|ess_nopk|frontier] [--scans N] [--summary FILE] [--force|--resume]
       ess-offline sweep MATRIX.ini --out DIR

sweep: runs the experiment matrix of MATRIX.ini (params/experiments/ holds Sec. 4.2.2 and 4.2.3)
with progress; finished runs (DIR/<run>/summary.json) are skipped, so an interrupted sweep
resumes. Writes DIR/results.csv (every scan of every run), DIR/fig_4_13_coverage.png and
DIR/summary.md (the thesis's comparisons computed from the results).

One mission without the robot (Sec. 4.2): a point scanner placed exactly at each scanning
position; the terrestrial scanner and the LiDAR are simulated by ray tracing TRUTH_WORLD's mesh
(usually a disturbed copy of PRIOR_WORLD, see 'ess-world disturb'); the LiDAR (at each SP and
every [offline] lidar_spacing_m while driving) feeds the dynamic model, the static model is
estimated from it (Sec. 3.4.3), the next SP is the best gain (Sec. 3.4.4-3.4.6; in the current
part with nbs_division, Sec. 3.4.7), or the frontier baseline's goal. Writes RUN_DIR:
  scans/scan_NN.pcd   each terrestrial scan as the scanner delivers it: an organised grid in the
                      scanner frame with the ESTIMATED pose ([offline] pose_error_*) in VIEWPOINT
                      (docs/scan-format.md); scan_NN.truth: the true pose and labels (evaluation)
  sps.csv             the scanning positions in order, phase, path length, gain, decision time,
                      model part (-1: no division)
  metrics.csv         S and S_M (eq. 3.7, 3.8) of both scanners' models after every scan
  dynamic.bt, static.bt, terrestrial.bt   the models (OctoMap)
  mission_path.png    path and SPs over the 2D projection; coverage.png: S, S_M per scan
  summary.json        nbs.num_scans, nbs.path_length_m, coverage.S_M_terrestrial,
                      coverage.S_M_lidar, nbs.mean_decision_s, ...
Options: --params FILE (default params/ess.ini: [pk], [nbs], [offline], and params/robot.ini's
[robot], [scanner.terrestrial], [scanner.lidar]; an unknown key is an error naming FILE:LINE),
--print-params prints the effective parameters and exits, --strategy and --scans
override [offline], --summary FILE merges the keys into FILE too, --force starts RUN_DIR's
mission again from scan 1 (the previous outputs are removed first).
RUN_DIR/mission.status says whether the mission is running, done or failed (with the reason); a
rerun into a RUN_DIR whose mission was interrupted (SIGINT, killed, a full disk) is refused with
what it holds: --resume goes on from its saved scans (each read back, not scanned again, so the
mission is the one an uninterrupted run flies), --force restarts it. RUN_DIR must not be, contain or
lie inside PRIOR_WORLD or TRUTH_WORLD.
Exit status: 0 done, 1 error, 2 usage error.
)";
}  // namespace

int sweepMain(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help"}, {"out"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  if (a.positional().size() != 1) throw ess::UsageError("sweep: expected one MATRIX.ini");
  if (!a.has("out")) throw ess::UsageError("sweep: --out DIR is required");
  const std::string out = a.get("out", "");
  std::filesystem::create_directories(out);
  ess::log::setFile(out + "/sweep.log");
  const auto s = ess::pipeline::runSweep(a.positional()[0], out, [](std::size_t d, std::size_t t, const std::string& id) {
    ess::log::info("sweep: ", d, "/", t, " ", id);
  });
  std::printf("sweep: %zu runs (%zu now, %zu done before); %s, %s\n", s.runs, s.done, s.skipped, s.csv.c_str(),
              s.markdown.c_str());
  return 0;
}

int main(int argc, char** argv) {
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
