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
  /// Recordings whose last event the end of the file cut short (a logger killed while writing:
  /// a power loss before `ess-launch --resume`): "FILE: N bytes"; the events before it are read.
  std::vector<std::string> cut_tails;
};
/// Reads RUN_DIR/lcm.log (and lcm.1.log, ... of a restarted logger, in order). ess::IoError on a
/// missing or corrupt log; a last event cut short by the end of a file is not an error (cut_tails).
MissionLog readMissionLog(const std::vector<std::string>& log_files);
/// A run directory's recordings in order: lcm.log, lcm.1.log, ... (a restarted logger's);
/// throws IoError naming the directory when there is none.
std::vector<std::string> missionLogFiles(const std::string& run_dir);

/// What a finished simulated mission's run directory shows, checked as every robustness test and
/// the `faults` benchmark require: the controller ended the deployment (ess-launch.log) after END
/// OF EXPERIMENT, no contact, every scan announced once (SCAN_DONE), present once with a valid
/// checksum and the localization's pose within `max_pose_error_m` of the simulator's truth
/// (evaluation only), no partial file, and every scan of the controller's journal at the start or
/// at its SP reached (never where a timeout left the robot). A scan announced again under a new
/// request (its SCAN_DONE was lost and the trigger re-announced the file) is one scan. With
/// `recovery_scans_ok`, a scan of the controller's recovery when stuck (Fig. 3.8: at the safe
/// checkpoint it went back to, or where it stands when it cannot go back) is counted, not a
/// problem: under injected faults.
struct MissionAudit {
  bool ended_deployment = false, reached_end = false;
  int contacts = 0;
  std::size_t journal_scans = 0;     ///< the scans the controller's journal counts as done
  std::size_t announced = 0;         ///< SCAN_DONE (once per request id)
  std::size_t valid = 0;             ///< present, checksum valid, the localization's pose, unique
  std::size_t duplicated = 0, missing = 0, bad_checksum = 0, partial_files = 0, off_sp = 0, pose_off = 0;
  std::size_t reannounced = 0;       ///< SCAN_DONE again for a file already announced (one scan)
  std::size_t recovery_scans = 0;    ///< scans of the recovery after STUCK (checkpoint, cannot go back)
  double max_pose_error_m = 0;       ///< of the scans present
  double sim_s = 0;                  ///< the mission's simulated time
  std::vector<std::string> problems; ///< each failed check, readable; empty: the mission completed
  bool completed() const { return problems.empty(); }
  /// Scans the journal counts that are not there valid and once.
  std::size_t lost() const { return journal_scans > valid ? journal_scans - valid : 0; }
};
MissionAudit auditMissionRun(const std::string& run_dir, std::size_t min_scans, double max_pose_error_m = 0.1,
                             bool recovery_scans_ok = false);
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
