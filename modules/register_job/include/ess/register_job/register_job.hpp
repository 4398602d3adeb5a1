#pragma once
// The job behind ess-register (issue #13): a run's scans + the prior world -> registered poses and
// a registration report as Leica Cyclone REGISTER 360 gives one. computeRegistration() returns the
// result as a value; one writer per output. Files and the clock live here; the algorithm is
// ess::registration.

#include "ess/common/json.hpp"
#include "ess/common/params.hpp"
#include "ess/registration/registration.hpp"
#include "ess/world/scene.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ess::regjob {

/// params/register.ini: [registration] (ess::registration::RegistrationConfig).
struct RegisterParams {
  registration::RegistrationConfig registration;
};
void declare(params::Schema& s, RegisterParams& p);
/// Reads an INI file; every bad value is an ess::ParseError naming the file, line and key.
RegisterParams readRegisterParams(const std::string& path);

struct RegisterJobOptions {
  std::string run_dir;    ///< a mission directory with scans/ (or the scans' directory itself)
  std::string prior_dir;  ///< world directory of the prior (its hall shell anchors the block)
  std::string out_dir;
  bool overwrite = false;
  /// Evaluation only (simulated runs): after the registration, compare the poses with the
  /// simulator's truth files beside the scans (scan_NN.truth) for the summary's pose_error keys.
  /// The registration never sees them: poses.csv is the same with or without.
  bool evaluate_truth = false;
};

/// The registered poses against the simulator's truth (evaluation only).
struct TruthEvaluation {
  bool done = false;
  std::size_t scans = 0;                          ///< registered scans with a truth file
  double pose_error_m_median = 0, pose_error_m_max = 0;
  double yaw_error_rad_max = 0, angle_error_rad_max = 0;
  double estimated_pose_error_m_median = 0;       ///< of the poses the scans carried (all scans)
};

struct RegisterTimings {
  double read_s = 0;      ///< reading the scans and building their pyramids
  double register_s = 0;  ///< links, graph, anchoring
  double total_s = 0;
};

struct RegisterJobResult {
  std::string run_dir, prior_dir;
  std::vector<std::string> scan_files;  ///< full paths, in the order of result.scans
  std::vector<std::string> pose_kinds;  ///< per scan: the kind of pose it carried (estimated, ground_truth, registered)
  std::size_t points_read = 0;
  std::shared_ptr<const world::Scene> prior;
  RegisterParams params;
  registration::RegistrationResult result;
  RegisterTimings timings;
  TruthEvaluation truth;                ///< only with evaluate_truth
};

/// Reads the truth file of every scan (io::truthPathOf) and compares (evaluation only). ParseError
/// or IoError naming a missing or bad truth file.
TruthEvaluation evaluateAgainstTruth(const RegisterJobResult& r);
/// Merges `keys` into the summary.json at `path` (created when missing), atomically.
void mergeSummary(const std::string& path, const Json& keys);

/// One scan as registration reads it: points in the scanner frame and the estimated pose.
struct ScanForRegistration {
  std::vector<Eigen::Vector3f> points_scanner;  ///< the returns (cells with no return left out), scanner frame
  Eigen::Isometry3d estimated_pose{Eigen::Isometry3d::Identity()};
  std::string pose_kind;                        ///< what the file says its pose is
  std::string scanner;                          ///< sensor, grid and resolution: scans of different scanners are not mixed
};
/// Reads a scan file (docs/scan-format.md), never its truth file. ParseError naming the file when
/// it does not parse, holds no return or its pose is not a finite rotation.
ScanForRegistration readScanForRegistration(const std::string& path);

/// Reads every input (errors name the file, before any work), then registers. `log` gets lines.
RegisterJobResult computeRegistration(const RegisterJobOptions& opt, const RegisterParams& params,
                                      const std::function<void(const std::string&)>& log = {}, bool bars = true);
/// computeRegistration, then every output into opt.out_dir atomically (nothing there on failure;
/// an existing out_dir without opt.overwrite fails before any work).
RegisterJobResult runRegisterJob(const RegisterJobOptions& opt, const RegisterParams& params,
                                 const std::function<void(const std::string&)>& log = {}, bool bars = true);

// Writers (each writes one file).
/// poses.csv: scan,status,x_m,y_m,z_m,qw,qx,qy,qz (scanner -> hall; a failed scan's row holds its
/// estimated pose and must not be merged).
std::string posesCsv(const RegisterJobResult& r);

/// For viewers (CloudCompare, MeshLab, pcl_viewer): each scan of `run_dir` as
/// `out_dir/scan_NN.ply`, hall-frame float x y z and uchar intensity (io::exportScanPly), at its
/// registered pose when `run_dir/registration/poses.csv` holds one, else at the file's pose.
/// `out_dir` is written atomically (a staging directory; `overwrite` replaces one that exists).
/// Returns the scans written; `log` gets a line per scan.
std::size_t exportPly(const std::string& run_dir, const std::string& out_dir, bool overwrite,
                      const std::function<void(const std::string&)>& log);
/// The report as Markdown and HTML (links.png inlined in the HTML).
std::string reportMarkdown(const RegisterJobResult& r);
std::string reportHtml(const RegisterJobResult& r, const std::string& links_png_path);
/// The registration.* keys.
Json summaryJson(const RegisterJobResult& r);
/// The links over the floor plan of the prior.
void drawLinks(const std::string& path, const RegisterJobResult& r);

}  // namespace ess::regjob
