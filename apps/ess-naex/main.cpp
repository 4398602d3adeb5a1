// ess-naex: the Naex-like baseline on the simulated robot (issue #15 item 3): LiDAR-only frontier
// exploration of a world, its 2 cm map, and the installation check on that map
// (ess::naexjob::runNaexJob).
#include "ess/check_job/check_params.hpp"
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/naex_job/naex_job.hpp"
#include "ess/nodes/app.hpp"

#include <cstdio>
#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-naex PRIOR_DIR TRUTH_DIR --out RUN_DIR [--params FILE] [--check-params FILE]
                [--max-sim-s S] [--no-check] [--force]

The Naex-like baseline (thesis Sec. 2.6, 4.1): the simulated robot (ess-husky, ess-renderer,
ess-slam, ess-nav and the explorer, in-process, the simulation clock as fast as possible)
explores TRUTH_DIR (the world the simulator renders, e.g. 'ess-world disturb' output) from the
prior's start with its LiDAR alone: frontier clusters chosen by reward over path cost, re-planned
as the map grows, a backup to the previous checkpoint when stuck, until no reachable frontier is
left or the [exploration] budget is spent, then back to the start. Every LiDAR scan is placed at the
localization's pose (never the ground truth) into a 2 cm point map. Then ess-check's job runs on
that map (--cloud) against PRIOR_DIR, with TRUTH_DIR as the truth for the evaluation figures.

  --params FILE        default params/deploy/nodes.ini ([exploration], [nav], [localization], [husky], ...);
                       params/experiments/naex_nine.ini holds the benchmark's budget
  --check-params FILE  default params/check.ini
  --max-sim-s S        safety stop in simulated seconds (default 7200)
  --no-check           only the exploration and its map
  --print-params       print the effective parameters and exit
  --force              replace an existing RUN_DIR

Writes RUN_DIR: map.pcd (the 2 cm map, hall frame), trajectory.tum (the localization's poses),
trajectory_truth.tum (evaluation), path.png (the path over the plan), summary.json (naex.*,
check.*), check/ (the check's report).
Exit status: 0 done, 1 error, 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params", "no-check", "force"}, {"params", "check-params", "out", "max-sim-s"});
    if (a.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) {
      std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file);
      return 0;
    }
    if (a.positional().size() != 2) throw ess::UsageError("expected PRIOR_DIR and TRUTH_DIR");
    if (!a.has("out")) throw ess::UsageError("--out RUN_DIR is required");
    ess::naexjob::NaexJobOptions o;
    o.prior_dir = a.positional()[0];
    o.truth_dir = a.positional()[1];
    o.out_dir = a.get("out", "");
    o.overwrite = a.flag("force");
    o.run_check = !a.flag("no-check");
    if (a.has("max-sim-s")) {
      o.max_sim_s = a.number("max-sim-s", 0);
      if (!(o.max_sim_s > 0)) throw ess::UsageError("--max-sim-s must be > 0");
    }
    const auto P = ess::nodes::readNodesParams(params_file);
    const auto cp = ess::checkjob::readCheckParams(a.get("check-params", ess::defaultParamsPath("check.ini")));
    const auto s = ess::naexjob::runNaexJob(o, P, cp, [](const std::string& l) { ess::log::info(l); });
    std::printf("naex: %.1f m, %.0f s simulated, %s map points, ended: %s; summary in %s/summary.json\n",
                ess::jsonNumber(s, "naex.path_m"), ess::jsonNumber(s, "naex.sim_s"), s["naex.map_points"].dump().c_str(),
                s["naex.end_reason"].get<std::string>().c_str(), o.out_dir.c_str());
    return 0;
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-naex: %s\n(run 'ess-naex --help' for usage)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-naex: error: %s\n", e.what());
    return 1;
  }
}
