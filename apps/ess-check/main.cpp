// ess-check: the installation check (thesis Sec. 3.6.2, 4.3): scans + prior world -> report.
#include "ess/io/params_file.hpp"
#include "ess/check_job/check_job.hpp"
#include "ess/check_job/check_report.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace {
const char* kUsage = R"(usage: ess-check RUN_DIR... | --cloud FILE  --prior WORLD_DIR --out REPORT_DIR [--truth TRUTH]
                 [--poses FILE] [--use-estimated-poses] [--params FILE] [--scans N] [--sp-series K,K,...]
                 [--summary FILE] [--force]

Checks the installation: which objects of the prior world stand where the layout says, which are
shifted and by how much (Sec. 3.6.2). RUN_DIR is a mission directory with scans/ (ess-offline,
later the robot): scans/scan_NN.pcd in the scanner frame with their pose (docs/scan-format.md),
placed at their REGISTERED poses (RUN_DIR/registration/poses.csv of ess-register, or --poses).
The truth files beside the scans are never read. Several RUN_DIRs (missions
with different numbers of SPs) add the error percentiles against the number of SPs (Fig. 4.18);
the last one is reported in full. --sp-series 10,15,20 does the same with the first K scans of
the (last) run.

  --cloud FILE       instead of RUN_DIRs: one point cloud in the hall frame (PCD or PLY), e.g. the
                     Naex baseline's 2 cm LiDAR map (Sec. 4.1); no viewpoints, so no rays are cast
  --prior WORLD_DIR  world directory of the prior (layout.tsv, world.ini, templates/)
  --truth TRUTH      ground_truth.csv of 'ess-world disturb', or its directory: adds the confusion
                     matrices (Tab. 4.1, 4.7), accuracy, sensitivity and the x-y errors, and the
                     density is computed on the objects at their true poses (the test model,
                     Sec. 4.1.2; check.density_model "truth", else "prior"). Only these evaluation
                     figures use the truth: the poses and classes are estimated without it
  --poses FILE       registered poses of the (last) run (scan,status,x_m,y_m,z_m,qw,qx,qy,qz);
                     default RUN_DIR/registration/poses.csv when it exists. A scan marked failed
                     is left out and listed in the report
  --use-estimated-poses  check scans that carry only an unregistered estimated pose (refused
                     otherwise); the report says so prominently. Ground-truth poses (ess-leica,
                     flagged) are accepted with a note
  --params FILE      default params/check.ini ([check], [report]); an unknown key is an error
                     naming FILE:LINE
  --print-params     print the effective parameters (units, defaults, ranges, meanings) and exit
  --scans N          use only the first N scans of each run
  --summary FILE     merge the check.* keys into FILE (a summary.json) too
  --force            replace an existing REPORT_DIR

Writes REPORT_DIR (atomically: nothing on failure): report.md and report.html (pictures inline),
opening with the shifted objects and their offsets, then the confusion tables; objects.csv (one
row per object: status, offsets, fitness, inliers, seen fraction, density, truth); map_errors.png
(Fig. 3.11, 4.19), error_scatter.png (Fig. 4.4), density.png (Fig. 4.17), percentiles.png
(Fig. 4.18, with a series), summary.json (check.accuracy@T, check.sensitivity@T,
check.median_xy_error_m, check.p90_xy_error_m, check.not_enough_data, check.density_model, timings).
The thesis's figures (Tab. 4.7, Fig. 4.23) are added when the prior is the built-in factory (its
layout, wherever it lies) and the truth's disturbance is 'nine' or 'small'.
Exit status: 0 done, 1 error, 2 usage error.
)";

std::vector<int> parseList(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string w;
  while (std::getline(ss, w, ',')) {
    char* end = nullptr;
    const long v = std::strtol(w.c_str(), &end, 10);
    if (w.empty() || *end != '\0' || v < 1) throw ess::UsageError("--sp-series: '" + w + "' is not a positive integer");
    out.push_back(static_cast<int>(v));
  }
  return out;
}

// Merges the check.* keys into an existing summary.json (or a new one).
void mergeSummary(const std::string& path, const ess::Json& keys) {
  ess::Json s = std::filesystem::exists(path) ? ess::Json::parse(ess::io::readFile(path)) : ess::Json::object();
  for (const auto& [k, v] : keys.items()) s[k] = v;
  ess::io::writeFileAtomic(path, s.dump(2) + "\n");
}

void printLine(const ess::checkjob::CheckJobResult& r, const std::string& out_dir) {
  std::printf("check: %zu objects, %d shifted (> %.3g m), %d not enough data; density (%s model) %.1f s, registration "
              "%.1f s, total %.1f s; report in %s/report.md\n",
              r.objects.size(), r.shifted_at_report_threshold, r.params.report_threshold_m, r.not_enough_data,
              ess::checkjob::toString(r.density_model), r.timings.density_s, r.timings.registration_s, r.timings.total_s,
              out_dir.c_str());
}
}  // namespace

int main(int argc, char** argv) {
  ess::io::useHugePageMalloc(argv);
  try {
    ess::Args a(argc, argv, 1, {"help", "force", "print-params", "use-estimated-poses"},
                {"prior", "truth", "out", "params", "scans", "sp-series", "summary", "poses", "cloud"});
    if (a.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    const std::string params_file = a.get("params", ess::defaultParamsPath("check.ini"));
    if (a.flag("print-params")) {
      std::cout << ess::io::printParams<ess::checkjob::CheckParams>(params_file);
      return 0;
    }
    if (a.positional().empty() == !a.has("cloud")) throw ess::UsageError("expected at least one RUN_DIR or --cloud FILE (not both)");
    if (!a.has("prior")) throw ess::UsageError("--prior WORLD_DIR is required");
    if (!a.has("out")) throw ess::UsageError("--out REPORT_DIR is required");
    ess::checkjob::CheckJobOptions opt;
    opt.run_dirs = a.positional();
    opt.cloud = a.get("cloud", "");
    opt.prior_dir = a.get("prior", "");
    opt.truth = a.get("truth", "");
    opt.out_dir = a.get("out", "");
    opt.overwrite = a.flag("force");
    opt.poses_file = a.get("poses", "");
    opt.use_estimated_poses = a.flag("use-estimated-poses");
    if (a.has("scans")) {
      opt.max_scans = static_cast<int>(a.integer("scans", 0));
      if (opt.max_scans < 1) throw ess::UsageError("--scans must be >= 1");
    }
    if (a.has("sp-series")) opt.sp_series = parseList(a.get("sp-series", ""));
    const auto params = ess::checkjob::readCheckParams(params_file);
    const auto r = ess::checkjob::runCheckJob(opt, params, [](const std::string& s) { ess::log::info(s); });
    if (!a.get("summary", "").empty()) mergeSummary(a.get("summary", ""), ess::checkjob::summaryJson(r));
    printLine(r, opt.out_dir);
    return 0;
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-check: %s\n(run 'ess-check --help' for usage)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-check: error: %s\n", e.what());
    return 1;
  }
}
