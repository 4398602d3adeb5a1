#pragma once
// The job behind ess-check: scans + prior world (+ ground truth) -> a report directory. Files,
// pictures and the clock live here; the algorithm is ess::check.

#include "ess/check/check.hpp"
#include "ess/check/classify.hpp"
#include "ess/common/json.hpp"
#include "ess/common/progress.hpp"

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace ess::checkjob {

/// params/check.ini: [check] (the algorithm) and [report].
struct CheckParams {
  check::CheckConfig check;
  double report_threshold_m = 0.02;  ///< threshold of the shifted list at the top of the report
  double report_border_m = 0.02;     ///< border of the headline accuracy (with ground truth)
};
/// Reads an INI file; every bad value is an ess::ParseError naming the file, section and key.
CheckParams readCheckParams(const std::string& path);

/// ground_truth.csv of ess-world disturb: name,dx_m,dy_m,dz_m,dyaw_rad,shifted. ParseError with
/// file and line on a bad row; IoError when missing.
std::map<std::string, check::TruthOffset> readGroundTruth(const std::string& path);

/// The scan files of a run directory (RUN/scans/*.ply|*.pcd, or RUN/*.ply|*.pcd), sorted by name.
std::vector<std::string> listScans(const std::string& run_dir);

struct CheckJobOptions {
  std::vector<std::string> run_dirs;  ///< the last is the one reported in full
  std::string prior_dir;              ///< world directory of the prior (layout.tsv, templates/)
  std::string truth;                  ///< ground_truth.csv or a directory holding it; "" = none
  std::string out_dir;
  int max_scans = 0;                  ///< > 0: only the first N scans of each run
  std::vector<int> sp_series;         ///< first-k-scan checks of the main run (Fig. 4.18)
  bool overwrite = false;
};

struct CheckJobResult {
  Json summary;  ///< check.* keys
  std::vector<check::ObjectResult> objects;
  std::shared_ptr<const check::MeasuredCloud> measured;  ///< the main run's merged cloud (benchmarks, tests)
  double read_s = 0, density_s = 0, registration_s = 0, total_s = 0;
};

/// Runs the check and writes out_dir atomically (nothing there on failure).
/// `log(line)` receives progress lines; bars go to stderr.
CheckJobResult runCheckJob(const CheckJobOptions& opt, const CheckParams& params,
                           const std::function<void(const std::string&)>& log = {}, bool progress_bars = true);

}  // namespace ess::checkjob
