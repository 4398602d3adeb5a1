#pragma once
// The check job's input files: scans of a run, the ground truth of a simulated run, and the true
// layout that only the evaluation figures (density, Sec. 4.1.2) may use.

#include "ess/check/classify.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/world/layout.hpp"

#include <Eigen/Geometry>

#include <map>
#include <string>
#include <vector>

namespace ess::checkjob {

using TruthMap = std::map<std::string, check::TruthOffset>;

/// ground_truth.csv of ess-world disturb: name,dx_m,dy_m,dz_m,dyaw_rad,shifted. ParseError with
/// file and line on a bad row; IoError when missing.
TruthMap readGroundTruth(const std::string& path);

/// The scan files of a run directory (RUN/scans/*.pcd, or RUN/*.pcd; *.ply too, so that a
/// world-frame scan of an earlier ESS is refused with its message), sorted by name.
std::vector<std::string> listScans(const std::string& run_dir);

/// One scan the check reads and the pose (scanner -> hall) its points are placed at.
struct ScanInput {
  std::string path;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  io::PoseKind source = io::PoseKind::Estimated;  ///< registered (poses file or file), estimated, ground_truth
};

/// The scans of a run with their poses (issue #13 item 4): a registration's poses file
/// (`poses_file`, or RUN/registration/poses.csv when it exists) gives the registered pose of each
/// scan it names; a scan it marks failed is left out (listed); a scan it does not name uses its
/// own pose when that is registered or ground_truth (a note); an unregistered estimated pose is
/// refused (ess::ParseError naming the file and what to do) unless `use_estimated`. Every header
/// is read and checked first (a bad scan is an error naming it), and scans of different scanners
/// (meta sensor, h_res_deg, v_res_deg or the grid size differ) are refused.
struct RunScans {
  std::string run_dir;
  std::vector<ScanInput> scans;     ///< used, in file order
  std::vector<std::string> failed;  ///< left out: failed registration (file names)
  std::string poses_file;           ///< the poses file used ("" none)
  int registered = 0, estimated = 0, ground_truth = 0;  ///< the used scans by their pose's source
  std::vector<std::string> notes;   ///< for the report
};
RunScans resolveRunScans(const std::string& run_dir, std::vector<std::string> files, const std::string& poses_file,
                         bool use_estimated);

/// The ground truth of --truth: ground_truth.csv itself, or a directory holding it (the disturbed
/// world of 'ess-world disturb', which also holds its layout.tsv and disturb.json).
struct TruthInput {
  std::string csv_path;
  TruthMap offsets;
  std::string layout_path;  ///< the disturbed world's layout.tsv ("" when --truth is a CSV)
  std::string preset;       ///< disturb.json's "preset" ("" when unknown)
};
TruthInput readTruthInput(const std::string& truth);

/// The test model of Sec. 4.1.2: the prior layout with every object at its true pose. Poses come
/// from the disturbed world's layout.tsv when there is one (matched by name), else from the prior
/// pose moved by the ground-truth offsets (x, y, z added, dyaw added to RZ: the motions 'ess-world
/// disturb' draws). Objects the truth does not name keep their prior pose; the order (and so the
/// scene order) is the prior's. For evaluation figures only: never the pose estimation's input.
world::Layout trueLayout(const world::Layout& prior, const TruthInput& truth);

/// A ground truth must name every object of the prior once and nothing else: a missing row
/// would count as "in place" and make the accuracy a figure over fewer objects than the hall
/// holds (a header-only file gave accuracy 1.0 over 0 objects). Throws ess::ParseError naming the
/// file, the count and the first names.
void requireTruthCoversPrior(const world::Layout& prior, const TruthInput& truth);

}  // namespace ess::checkjob
