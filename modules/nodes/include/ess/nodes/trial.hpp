#pragma once
// ess-trial (marker-assisted localization trials, thesis Sec. 3.6.2, 5.3.2): a drive recorded in
// simulation (the Husky along a scripted path, the Embree LiDAR; an LCM log with ODOMETRY,
// LIDAR_SCAN and GROUND_TRUTH_POSE), then the same drive localized with each of several marker
// layouts: the camera images of a layout are rendered at the drive's true poses (the simulator's
// job: `CameraFactory`), the localizer sees only LiDAR, odometry and images. The ground truth is
// read only by the evaluation (ATE / RPE in x, y, yaw), the error over the path, a map of where
// the error grows or the ICP is degenerate with suggested marker positions; report.md,
// report.html, summary.json.

#include "ess/common/json.hpp"
#include "ess/nodes/params.hpp"
#include "ess/sensors/sources.hpp"
#include "ess/world/scene.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ess::nodes {

/// One leg of the scripted drive: (v, w) for a duration.
struct DriveLeg {
  double v_mps = 0, w_radps = 0, seconds = 0;
};
/// "v,w,s;v,w,s;..." -> legs; throws std::invalid_argument.
std::vector<DriveLeg> parseDrive(const std::string& text);

/// Simulates the drive on `scene` in-process (memq://) and writes `log_path` (LCM log). Returns
/// the number of LiDAR scans.
long recordDrive(const world::Scene& scene, const NodesParams& P, const std::vector<DriveLeg>& legs, const std::string& log_path);

struct TrialLayout {
  std::string name;                          ///< "none" or the file's stem
  std::vector<localization::MapMarker> markers;
};

/// Makes the simulated camera for a layout (nullptr: no camera).
using CameraFactory = std::function<std::unique_ptr<sensors::CameraSource>(const std::vector<localization::MapMarker>&)>;

/// Runs every layout on the drive and writes the report into `out_dir` (StagingDir). Returns the
/// summary.
Json runTrial(const std::string& log_path, const world::Scene& scene, const NodesParams& P, const std::vector<TrialLayout>& layouts,
              const CameraFactory& camera, const TagDetectorFn& detector, const std::string& out_dir);

}  // namespace ess::nodes
