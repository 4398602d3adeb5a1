#pragma once
// The job behind ess-check (thesis Sec. 3.6.2, 4.3): scans + prior world (+ ground truth) -> a
// result value (computeCheck), then one writer per output file (check_report.hpp,
// check_pictures.hpp). Files and the clock live here; the algorithm is ess::check.

#include "ess/check/check.hpp"
#include "ess/check/classify.hpp"
#include "ess/check/evidence.hpp"
#include "ess/check_job/check_inputs.hpp"
#include "ess/check_job/check_params.hpp"
#include "ess/world/scene.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ess::checkjob {

struct CheckJobOptions {
  std::vector<std::string> run_dirs;  ///< the last is the one reported in full
  std::string prior_dir;              ///< world directory of the prior (layout.tsv, templates/)
  std::string truth;                  ///< ground_truth.csv or the disturbed world holding it; "" = none
  std::string out_dir;
  int max_scans = 0;                  ///< > 0: only the first N scans of each run
  std::vector<int> sp_series;         ///< first-k-scan checks of the main run (Fig. 4.18)
  bool overwrite = false;
  std::string poses_file;             ///< registered poses of the main run ("" = RUN/registration/poses.csv if any)
  bool use_estimated_poses = false;   ///< accept scans that carry only an unregistered estimated pose
  /// Instead of run_dirs (which must then be empty): one point cloud in the hall frame (PCD or PLY,
  /// io::readCloud; e.g. the Naex baseline's 2 cm LiDAR map, Sec. 4.1). It carries no viewpoints,
  /// so no rays are cast (no object is found missing by rays); labels are never read.
  std::string cloud;
};

/// Which model the density's reference points were sampled on (Sec. 4.1.2: "the point cloud
/// density has to be computed using the test model", else shifted objects look undercovered).
enum class DensityModel {
  Prior,  ///< the prior layout (the field case: no truth)
  Truth,  ///< the objects at their true poses (simulated runs with --truth)
};
const char* toString(DensityModel m);

/// The thesis figures the report compares with (Sec. 4.3), decided by thesisReference().
enum class ThesisReference {
  None,
  Nine,   ///< the built-in factory, 'nine' disturbance: Tab. 4.1, 4.7
  Small,  ///< the built-in factory, 'small' disturbance: Fig. 4.23, 4.24
};

/// One point of the error percentiles against the number of SPs (Fig. 4.18).
struct SeriesPoint {
  int sps = 0;
  double p50 = NAN, p75 = NAN, p90 = NAN;
  int not_enough = 0;
  std::vector<check::Classification> cls;  ///< per threshold, at the report border
};

struct CheckTimings {
  double read_s = 0;          ///< reading and downsampling the main run's scans
  double density_s = 0;
  double registration_s = 0;
  double evidence_s = 0;      ///< missing and unexpected equipment after the registration
  double total_s = 0;
};

/// Everything the check found; the writers turn it into files.
struct CheckJobResult {
  // Inputs.
  std::string prior_dir, run_dir;                     ///< run_dir: the cloud's path with a cloud input
  bool from_cloud = false;                            ///< the measured points came from one point cloud (opt.cloud)
  std::size_t scans = 0;                              ///< of the main run (used)
  RunScans scan_poses;                                ///< the main run's scans and where their poses came from
  CheckParams params;
  std::shared_ptr<const world::Scene> prior;          ///< the prior scene (pictures)
  bool have_truth = false;
  TruthInput truth;                                   ///< empty unless have_truth
  // Measured cloud.
  std::shared_ptr<const check::MeasuredCloud> measured;  ///< the main run's merged cloud (benchmarks, tests)
  std::size_t points_read = 0, points_kept = 0;
  // Per object (prior scene order).
  std::vector<check::ObjectResult> objects;
  int not_enough_data = 0;
  int missing = 0;                                    ///< status Missing (rays passed through)
  int configuration_differs = 0;                      ///< judged articulated objects whose configuration differs
  int shifted_at_report_threshold = 0;
  // Unexpected equipment: clusters of unexplained occupancy, by decreasing size.
  std::vector<check::UnexpectedCluster> unexpected;
  std::size_t rays_cast = 0;                          ///< of the main run, through the prior surfaces
  // Density (Fig. 3.10, 4.17).
  check::DensityResult density;
  DensityModel density_model = DensityModel::Prior;
  std::shared_ptr<const world::Scene> density_scene;  ///< the scene density_model names (== prior, or true poses)
  // With truth: confusion matrices [border][threshold] (Tab. 4.1, 4.7) and x-y errors (Ok objects).
  std::vector<std::vector<check::Classification>> classification;
  std::size_t report_border_index = 0;                ///< borders_m index of params.report_border_m
  std::vector<double> xy_errors;
  check::EventCounts missing_eval, configuration_eval;  ///< with truth: the new findings against it
  std::vector<check::AddedMatch> added_matches;       ///< with truth: each added object's cluster
  std::vector<SeriesPoint> series;                    ///< sorted by SPs; empty without series or truth
  ThesisReference thesis = ThesisReference::None;
  CheckTimings timings;

  bool shifted(const check::ObjectResult& o) const;   ///< Ok and shifted at the report threshold
  const check::TruthOffset* truthOf(const std::string& name) const;  ///< nullptr without a row
  bool havePercentiles() const { return have_truth && series.size() >= 2; }
};

/// Runs the check (no files written). `log(line)` receives progress lines; bars go to stderr.
/// Every input error (world, truth, scans) is thrown before the scans are read.
CheckJobResult computeCheck(const CheckJobOptions& opt, const CheckParams& params,
                            const std::function<void(const std::string&)>& log = {}, bool progress_bars = true);

/// computeCheck, then every output into opt.out_dir atomically (nothing there on failure; an
/// existing out_dir without opt.overwrite fails before any work).
CheckJobResult runCheckJob(const CheckJobOptions& opt, const CheckParams& params,
                           const std::function<void(const std::string&)>& log = {}, bool progress_bars = true);

/// The thesis figures to compare with: only when the prior is the built-in factory (its layout is
/// world::generateFactoryWorld()'s: the same objects, templates and poses) and a truth is given;
/// the disturbance is disturb.json's preset when --truth is the disturbed world, else read from
/// the ground truth (exactly 9 shifted: 'nine'; a third or so: 'small'). Never from a path's name.
ThesisReference thesisReference(const world::Layout& prior, const TruthInput* truth);

}  // namespace ess::checkjob
