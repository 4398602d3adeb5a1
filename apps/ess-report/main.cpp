// ess-report: the report of a robot mission (issue #15): its LCM log, planner, registration and
// check outputs, evaluated against the simulator's truth (the job is ess::report).
#include "ess/mission_report/mission_report.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/params_file.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/offline.hpp"

#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-report RUN_DIR --prior WORLD_DIR --truth WORLD_DIR [--params FILE] [--summary FILE]
                  [--wall-s T] [--coverage-stride N]

The report of a mission flown by the robot (ess-launch params/deploy/sim.ini): reads RUN_DIR's
lcm.log (GROUND_TRUTH_POSE, LOCALIZATION_POSE, MISSION_STATE, BASE_STATE, SCAN_DONE), the
planner's planner/sps.csv, the registration's registration/poses.csv, the scans (scans/*.pcd and
their .truth files) and the check's keys in the summary, and writes RUN_DIR/report/ (atomically):
report.md and report.html with the path over the plan (path.png), the state timeline, the
localization error along the path (localization_error.png), the scans with their registration
corrections, the coverage after every scan (coverage.png) and the check's results.
Evaluation only: the simulator's truth it reads never goes back into the mission.

  --prior WORLD_DIR  the prior world (the plan)
  --truth WORLD_DIR  the simulated hall (the truth: coverage)
  --params FILE      default params/ess.ini ([pk] resolution_m: the coverage voxels)
  --print-params     print the effective parameters and exit
  --summary FILE     read registration.* / check.* from FILE and merge the mission.* and
                     localization.* keys into it
  --wall-s T         the mission's wall time (mission.wall_s), when the caller measured it
  --coverage-stride N  coverage from every N-th return of a scan (default 2)
Exit status: 0 ok, 1 error (a missing or corrupt log, bad worlds), 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"prior", "truth", "params", "summary", "wall-s", "coverage-stride"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("ess.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::pipeline::EssParams>(params_file); return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one RUN_DIR");
    if (!a.has("prior") || !a.has("truth")) throw ess::UsageError("--prior and --truth are required");
    const auto P = ess::pipeline::readOfflineParams(params_file);
    ess::report::MissionReportOptions o;
    o.run_dir = a.positional()[0];
    o.prior_dir = a.get("prior", "");
    o.truth_dir = a.get("truth", "");
    o.summary_path = a.get("summary", "");
    o.resolution_m = P.resolution_m;
    o.wall_s = a.number("wall-s", -1.0);
    o.coverage_stride = static_cast<int>(a.integer("coverage-stride", 2));
    if (o.coverage_stride < 1) throw ess::UsageError("--coverage-stride must be >= 1");
    ess::io::removeStagingOnSignals();
    const auto keys = ess::report::writeMissionReport(o);
    std::cout << "ess-report: " << o.run_dir << "/report/report.html\n" << keys.dump(2) << "\n";
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-report: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-report: ", e.what());
    return 1;
  }
}
