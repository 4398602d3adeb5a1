// ess-plan: the ESS Prior-Knowledge phase on a prior world -> ordered scanning positions.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/common/progress.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/params_file.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/pk_plan.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-plan PRIOR --out RUN_DIR [--params FILE] [--force]

Runs the Prior-Knowledge phase of ESS (thesis Sec. 3.3) on PRIOR, a world directory (layout.tsv,
world.ini, templates/; voxelized at [pk] resolution_m) or an OctoMap .bt, and writes RUN_DIR:
  sps.csv, sps.json      ordered scanning positions: position, order, predicted new voxels,
                         cumulative coverage; greedy and 2-opt orders
  paths.csv              the shortest paths between consecutive SPs
  candidates.csv         every candidate with its visibility count
  visibility.ply         the SPs' visible voxels (label: first SP in path order that sees it)
  pk_output.png          Fig. 3.5-style picture; pk_candidates.png (Fig. 3.2/4.15);
                         pk_visibility_3d.png (Fig. 3.4)
  summary.json           pk.num_sps, pk.num_candidates, pk.predicted_coverage,
                         pk.path_length_greedy_m, pk.path_length_2opt_m, pk.runtime_s, pk.status
  plan.log               the log of the run
Options:
  --params FILE   parameters (default params/ess.ini, which includes params/robot.ini; every key
                  documented there; an unknown key is an error naming FILE:LINE)
  --print-params  print the effective parameters (the file's format, with units, defaults,
                  ranges and meanings) and exit
  --summary FILE  merge the pk.* keys into FILE instead of RUN_DIR/summary.json
  --force         replace the previous plan in RUN_DIR (its other files are kept)
The plan is written beside RUN_DIR and moved into it when complete: a failure (e.g. a full disk)
or SIGINT leaves RUN_DIR as it was. RUN_DIR must not be, contain or lie inside PRIOR.
Exit status: 0 planned, 3 planning failed with a reason (pk.status in summary.json: empty_model,
start_outside, start_occupied, start_unreachable, no_candidates), 1 input error, 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  ess::io::useHugePageMalloc(argv);
  try {
    ess::Args a(argc, argv, 1, {"help", "force", "print-params"}, {"out", "params", "summary"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("ess.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::pipeline::EssParams>(params_file); return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one PRIOR (world directory or .bt)");
    if (!a.has("out")) throw ess::UsageError("--out RUN_DIR is required");
    const std::string out = a.get("out", "");
    const auto params = ess::pipeline::readPlanParams(params_file);
    ess::io::refuseOutputOverInputs(out, {a.positional()[0]});
    const auto prior = ess::pipeline::loadPrior(a.positional()[0], params.resolution_m);
    namespace fs = std::filesystem;
    if (fs::exists(out + "/sps.csv") && !a.flag("force"))
      throw ess::IoError(out + ": holds a previous plan (use --force to overwrite)");
    ess::io::removeStagingOnSignals();
    fs::create_directories(out);
    ess::log::setFile(out + "/plan.log");
    ess::log::info("ess-plan: prior ", prior.source, ", ", prior.grid->count(ess::raycast::VoxelState::Occupied),
                   " occupied voxels");
    // The plan is written into <out>.partial-<pid> and moved into RUN_DIR when complete: a failure
    // (a full disk) leaves RUN_DIR as it was (the previous plan, with --force, included).
    const std::string summary = a.get("summary", "");
    std::vector<std::string> owned = ess::pipeline::planOutputs();
    if (!summary.empty()) owned.erase(std::find(owned.begin(), owned.end(), "summary.json"));
    ess::io::StagingDir stage(out, true);
    if (summary.empty() && fs::exists(out + "/summary.json"))  // its other keys are kept (merged)
      fs::copy_file(out + "/summary.json", stage.file("summary.json"));
    ess::ProgressBar bar("visibility");
    const auto s = ess::pipeline::runPlan(prior, params, stage.path(), bar.fn(), summary);
    stage.commitInto(owned);
    const std::string status = s.at("pk.status").get<std::string>();
    if (status != "ok") {
      ess::log::error("ess-plan: planning failed (", status, "): ", s.at("pk.message").get<std::string>());
      return 3;
    }
    ess::log::info("ess-plan: ", s.at("pk.num_sps").get<double>(), " SPs from ", s.at("pk.num_candidates").get<double>(),
                   " candidates, predicted coverage ", s.at("pk.predicted_coverage").get<double>(), ", path ",
                   s.at("pk.path_length_2opt_m").get<double>(), " m (greedy ", s.at("pk.path_length_greedy_m").get<double>(),
                   " m), ", s.at("pk.runtime_s").get<double>(), " s");
    std::printf("plan in %s (picture: %s/pk_output.png)\n", out.c_str(), out.c_str());
    return 0;
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-plan: %s\n(run 'ess-plan --help' for usage)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-plan: error: %s\n", e.what());
    return 1;
  }
}
