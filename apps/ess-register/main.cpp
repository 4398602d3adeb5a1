// ess-register: terrestrial scan registration (issue #13): a run's scans + the prior world ->
// registered poses and a registration report (the job is ess::regjob).
#include "ess/register_job/register_job.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/params_file.hpp"

#include <cstdio>
#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-register RUN_DIR --prior WORLD_DIR --out OUT_DIR [--params FILE] [--summary FILE]
                    [--evaluate-truth] [--force]
       ess-register RUN_DIR --export-ply OUT_DIR [--force]

Registers the terrestrial scans of a run the way Leica Cyclone REGISTER 360 does, then anchors
them to the hall: overlapping scans are paired from the poses they carry (the estimated ones) and
registered by robust point-to-plane ICP, coarse to fine; a pose graph of every usable pair is
optimised globally; the whole block is anchored on the prior's parts that do not move (floor,
walls, roof, pillars: never the objects, which may have moved). A link the geometry cannot
constrain (a corridor) is flagged degenerate; a scan that joins no other is reported and never
placed. RUN_DIR is a mission directory with scans/ (ess-offline, the robot) or the scans' directory.

  --prior WORLD_DIR  world directory of the prior (layout.tsv, world.ini, templates/)
  --params FILE      default params/register.ini ([registration]); an unknown key is an error
                     naming FILE:LINE
  --print-params     print the effective parameters (units, defaults, ranges, meanings) and exit
  --summary FILE     merge the registration.* keys into FILE (a summary.json) too
  --evaluate-truth   simulated runs: after registering, compare the poses with the simulator's
                     truth files beside the scans (scan_NN.truth) and add registration.pose_error_*
                     to the summary and the report; the registration itself never reads them
  --force            replace an existing OUT_DIR
  --export-ply DIR   for viewers (CloudCompare, MeshLab, pcl_viewer): write each scan as DIR/scan_NN.ply
                     (hall-frame float x y z, uchar intensity) at its registered pose from
                     RUN_DIR/registration/poses.csv, else at the pose in the file; then exit

Writes OUT_DIR (atomically: nothing on failure): poses.csv (scan,status,x_m,y_m,z_m,qw,qx,qy,qz:
scanner -> hall; status registered or failed, a failed scan's row holds the pose it carried and is
never merged), report.md and report.html (per link: overlap, residual, correction; per scan: its
correction; warnings for weak, failed and degenerate links and for a scan that joins no other),
links.png (the links over the floor plan), summary.json (registration.* keys).
Exit status: 0 done (also when some scans failed: see poses.csv), 1 error, 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  ess::io::useHugePageMalloc(argv);
  try {
    ess::Args a(argc, argv, 1, {"help", "force", "print-params", "evaluate-truth"}, {"prior", "out", "params", "summary", "export-ply"});
    if (a.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    const std::string params_file = a.get("params", ess::defaultParamsPath("register.ini"));
    if (a.flag("print-params")) {
      std::cout << ess::io::printParams<ess::regjob::RegisterParams>(params_file);
      return 0;
    }
    if (a.positional().size() != 1) throw ess::UsageError("expected one RUN_DIR");
    if (a.has("export-ply")) {
      const std::size_t n = ess::regjob::exportPly(a.positional()[0], a.get("export-ply", ""), a.flag("force"),
                                                   [](const std::string& s) { ess::log::info(s); });
      std::printf("register: %zu scans exported to %s\n", n, a.get("export-ply", "").c_str());
      return 0;
    }
    if (!a.has("prior")) throw ess::UsageError("--prior WORLD_DIR is required");
    if (!a.has("out")) throw ess::UsageError("--out OUT_DIR is required");
    ess::regjob::RegisterJobOptions opt;
    opt.run_dir = a.positional()[0];
    opt.prior_dir = a.get("prior", "");
    opt.out_dir = a.get("out", "");
    opt.overwrite = a.flag("force");
    opt.evaluate_truth = a.flag("evaluate-truth");
    const auto params = ess::regjob::readRegisterParams(params_file);
    ess::io::removeStagingOnSignals();
    const auto r = ess::regjob::runRegisterJob(opt, params, [](const std::string& s) { ess::log::info(s); });
    if (!a.get("summary", "").empty()) ess::regjob::mergeSummary(a.get("summary", ""), ess::regjob::summaryJson(r));
    std::printf("register: %zu of %zu scans registered, %zu links, %zu warnings, %.1f s; poses in %s/poses.csv\n",
                r.result.registered(), r.result.scans.size(), r.result.links.size(), r.result.warnings.size(),
                r.timings.total_s, opt.out_dir.c_str());
    return 0;
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-register: %s\n(run 'ess-register --help' for usage)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-register: error: %s\n", e.what());
    return 1;
  }
}
