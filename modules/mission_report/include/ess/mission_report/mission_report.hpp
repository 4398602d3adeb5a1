#pragma once
// The report of a robot mission (issue #15): the run directory of a mission flown through the
// launcher (lcm.log, scans/, planner/, registration/, check/, the controller's timeline) ->
// report.md / report.html with the path over the plan, the state timeline, the localization
// error along the path, the scans with their registration corrections, the coverage after every
// scan and the check's results; and the mission.* / localization.* summary keys.
// Evaluation: this is the one place that reads the simulator's truth of a mission (the
// GROUND_TRUTH_POSE in the log, the scans' .truth files, the truth world); nothing it computes
// goes back into the mission.

#include "ess/common/json.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace ess::report {

struct StampedPose2 {
  double t_s = 0;  ///< simulated time (the message's utime)
  double x = 0, y = 0, yaw = 0;
};

struct StateChange {
  double t_s = 0;
  int state = 0;          ///< mission_state_t's codes
  std::string name;       ///< "IDLE", "SCANNING", ...
  std::string cause;
  int sps_done = 0;
};

struct ScanEvent {
  double t_s = 0;
  std::int64_t request_id = 0;
  std::string path;       ///< as SCAN_DONE gave it
  Eigen::Vector3d position{Eigen::Vector3d::Zero()};  ///< the pose written (the estimate)
};

/// What a mission's LCM log says (events in log order; the messages' own simulated times).
struct MissionLog {
  std::vector<StampedPose2> truth;     ///< GROUND_TRUTH_POSE (simulator: evaluation only)
  std::vector<StampedPose2> estimate;  ///< LOCALIZATION_POSE
  std::vector<StateChange> states;     ///< MISSION_STATE when the state changed
  std::vector<ScanEvent> scans;        ///< SCAN_DONE (once per request id)
  std::vector<std::string> scan_failures;  ///< SCAN_FAILED reasons
  int contacts = 0;                    ///< BASE_STATE collided: rising edges
  double sim_s = 0;                    ///< last simulated time seen (SIM_CLOCK or any message)
  long events = 0, malformed = 0;
  std::string final_state;             ///< the last MISSION_STATE's state name ("" none)
  bool reached_end = false;            ///< END_OF_EXPERIMENT was entered
};
/// Reads RUN_DIR/lcm.log (and lcm.1.log, ... of a restarted logger, in order). ess::IoError on a
/// missing or corrupt log.
MissionLog readMissionLog(const std::vector<std::string>& log_files);
/// "IDLE", "SCANNING", ..., "END_OF_EXPERIMENT"; "?" otherwise.
std::string missionStateName(int state);

/// The estimate against the truth at the estimate's times (truth interpolated linearly).
struct LocalizationError {
  std::vector<double> along_m;  ///< distance driven (truth) at each estimate
  std::vector<double> err_xy_m, err_yaw_deg;
  double ate_xy_m = 0;          ///< RMS of err_xy_m
  double max_xy_m = 0, ate_yaw_deg = 0;
  double path_m = 0;            ///< length of the true path
};
LocalizationError localizationError(const std::vector<StampedPose2>& truth, const std::vector<StampedPose2>& estimate);

struct MissionReportOptions {
  std::string run_dir;        ///< the mission's run directory
  std::string prior_dir;      ///< the prior world (the plan)
  std::string truth_dir;      ///< the simulated hall (evaluation: coverage)
  std::string summary_path;   ///< summary.json to read (registration.*, check.*) and merge into; "" none
  double resolution_m = 0.1;  ///< coverage voxel edge ([pk] resolution_m)
  int coverage_stride = 2;    ///< coverage from every n-th return of each scan (a 0.05 deg scan at 2: ~0.1 deg)
  double wall_s = -1;         ///< the mission's wall time when known (the demo measures it), < 0 unknown
};

/// Writes RUN_DIR/report/ (report.md, report.html, path.png, localization_error.png,
/// coverage.png, timeline.png when the controller wrote one) atomically and returns the summary
/// keys (also merged into summary_path): mission.state_final, mission.scans, mission.contacts,
/// mission.unreachable_sps, mission.path_m, mission.sim_s, mission.wall_s, localization.ate_xy_m,
/// localization.max_xy_m, localization.ate_yaw_deg, mission.coverage_S_final.
Json writeMissionReport(const MissionReportOptions& opt);

}  // namespace ess::report
