#pragma once
// ess-planner's node (issue #15 item 1): ESS online on the robot. It owns a mission::MissionCore
// (the PK SPs from the prior, then Next-Best-Scan on the dynamic model, Sec. 3.4) and drives it
// from the bus:
//   - LIDAR_SCAN + LOCALIZATION_POSE: each sweep is placed at the localization pose interpolated to
//     the sweep's time, composed with the [robot] LiDAR mount (never at the message's
//     sensor_position, the simulator's truth; GROUND_TRUTH_POSE is never subscribed), and
//     integrated into the core's dynamic model as ess-offline does: one sweep every
//     lidar_spacing_m of travel plus one at each SP, every point_stride-th return;
//   - MISSION_STATE (SCANNING) / SCAN_REQUEST: while the terrestrial scan runs, the first sweep at
//     the SP is integrated, the scan is marked done in the core and the next SP is computed at once
//     (Sec. 3.4), so that the reply is ready when the request comes; decisions are timed;
//   - NEXT_SP_REQUEST -> NEXT_SP_REPLY: GO x, y (the core's GoTo) or DONE with the reason (its
//     ReturnToStart or Done: the controller drives back to the start, END OF EXPERIMENT). The
//     request's last_result says what became of the last SP: "scanned" (reached and scanned), or a
//     failure ("the goal was refused: ...", unreachable, ...): the SP is skipped with the reason
//     (Sec. 5.3.1) and another is chosen. A request repeated with the same request_id, or sent
//     again under a new id before the controller acted on the reply (ControllerNode's retry), gets
//     the same reply.
// In a lockstep simulation it acknowledges SIM_CLOCK ticks (the clock waits for its decisions).
// It writes into its run directory, atomically after every SP and at the end: sps.csv (the one
// schema, io::SpsRow, with status scanned | skipped and the reason), planner.json (counts, stop
// reason, the skipped SPs with their reasons, decision times) and sps.png (the SPs over the dynamic
// model's projection, the driven path, the skipped SPs).
// Crash-safe (issue #16): planner.state holds the mission (the core's saveState(): the models, the
// SPs, the outstanding action) and the node's protocol state (the reply ready or last sent, the
// SP under way), written atomically after every SP, every reply (before it is sent) and every
// state_every_sweeps integrated sweeps. A planner started on a run directory whose planner.state
// is this launch's (ESS_LAUNCH_ID; without one, the same parent process) goes on from it: a
// respawn answers the controller's next request as the killed planner would have.

#include "ess/mission/mission_core.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/scan_pose_match.hpp"
#include "ess/sensors/images.hpp"

#include <ess_msgs/next_sp_reply_t.hpp>

#include <Eigen/Geometry>

#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace ess_msgs {
struct lidar_scan_t;
struct mission_state_t;
struct next_sp_request_t;
struct pose_cov_t;
}  // namespace ess_msgs

namespace ess::nodes {

/// [planner] (ess-planner); lidar_spacing_m is params/ess.ini's [offline] value (as ess-offline),
/// base_T_lidar the [robot] LiDAR mount.
struct PlannerConfig {
  int point_stride = 2;               ///< every n-th LiDAR return is integrated (1: all)
  std::int64_t pose_max_gap_us = 300000;  ///< a sweep is placed between two poses at most this far apart (or at one this close)
  int max_pending_scans = 20;         ///< sweeps waiting for their localization pose (older ones dropped)
  double sp_tolerance_m = 0.75;       ///< a scan this close to the SP is at it (and the start scan is the first SP's)
  double lidar_spacing_m = 1.0;       ///< m of travel between integrated sweeps ([offline] lidar_spacing_m; 0: at SPs only)
  double trail_spacing_m = 0.2;       ///< the driven path of the picture, one point per this much travel
  int state_every_sweeps = 10;        ///< the state file is also written after this many integrated sweeps (0: at SPs only)
  Eigen::Isometry3d base_T_lidar{Eigen::Isometry3d::Identity()};  ///< LiDAR -> base_link ([robot])
  void checkValid() const;
};

/// One row of sps.csv: an SP the mission chose and what became of it.
struct PlannerSp {
  int index = 0;                     ///< 1-based, in the order they were settled
  std::string phase;                 ///< pk, start, nbs, frontier, revisit; extra: a scan the core did not ask for
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};  ///< scanned: where; skipped: the SP
  std::size_t gain = 0;
  double path_m = 0;                 ///< the core's path when it was settled
  double decision_s = 0;             ///< steady-clock seconds of the next() that chose it
  std::string status;                ///< scanned | skipped
  std::string reason;                ///< skipped: why; scanned: a note (off the SP, ...), may be empty
};

/// What the node counted (planner.json).
struct PlannerCounters {
  long lidar_received = 0, lidar_placed = 0, lidar_integrated = 0, lidar_at_sps = 0;
  long lidar_no_pose = 0;            ///< dropped: no localization pose near their time
  long poses = 0, requests = 0, replies = 0, repeated = 0;
  long precomputed = 0;              ///< replies ready before their request came (computed while scanning)
  long scan_events = 0;
  double integrate_s = 0;            ///< steady-clock seconds spent placing points and integrating sweeps
};

class PlannerNode {
 public:
  using Stopwatch = mission::MissionCore::Stopwatch;
  /// `prior`: the prior model (its geometry is the models'); `start_xy`: where the robot starts and
  /// ends. The PK phase is planned here (std::runtime_error when it fails). `run_dir` (created):
  /// where the outputs go ("" : none). `stopwatch`: seconds for the decision times (default the
  /// steady clock; never used for a decision).
  PlannerNode(Bus& bus, PlannerConfig cfg, const raycast::StateGrid& prior, const Eigen::Vector2d& start_xy,
              const mission::MissionConfig& mission, std::string run_dir = "", Stopwatch stopwatch = {});
  PlannerNode(const PlannerNode&) = delete;
  PlannerNode& operator=(const PlannerNode&) = delete;

  /// The channels it subscribes to (never GROUND_TRUTH_POSE).
  static std::vector<std::string> channels();
  const mission::MissionCore& core() const { return core_; }
  const std::vector<PlannerSp>& sps() const { return sps_; }
  const PlannerCounters& counters() const { return n_; }
  /// The replies sent, in order (repeats included); after a resume, from the last one sent before.
  const std::vector<ess_msgs::next_sp_reply_t>& replies() const { return replies_; }
  /// Steady-clock seconds of every next() (the decisions).
  const std::vector<double>& decisionTimes() const { return decisions_; }
  /// The experiment ended (the controller back in IDLE after END OF EXPERIMENT).
  bool finished() const { return finished_; }
  const std::string& stopReason() const { return stop_reason_; }
  /// The time of the latest localization pose (0: none yet).
  std::int64_t latestUtime() const { return latest_ ? latest_->first : 0; }
  /// sps.csv, planner.json, sps.png into the run directory (atomically); nothing without one.
  void writeOutputs() const;
  /// The planner went on from its run directory's planner.state (a respawn).
  bool resumed() const { return resumed_; }
  /// planner.state's bytes: the node's state and the core's (see the class comment).
  std::string stateBytes() const;
  /// Writes planner.state (atomically); false, logged, when it could not be written.
  bool writeState() const;

 private:
  enum class Await { Nothing, Sp, Return, FinalReturn, Scan };
  struct Placed {
    std::int64_t utime = 0;
    Eigen::Isometry3d base{Eigen::Isometry3d::Identity()};    ///< the localization's, at the sweep's time
    Eigen::Isometry3d sensor{Eigen::Isometry3d::Identity()};  ///< base * the LiDAR mount
    sensors::RangeImage image;
  };
  void onPose(const ess_msgs::pose_cov_t& m);
  void onScan(const ess_msgs::lidar_scan_t& m);
  void onMissionState(const ess_msgs::mission_state_t& m);
  void onRequest(const ess_msgs::next_sp_request_t& r);
  void scanEvent(std::int64_t utime, const std::string& cause);
  void placePending();
  void placed(Placed p);
  void integrate(const Placed& p);
  void scanStep(const Eigen::Vector2d& xy, const Placed* sp_scan);
  void decide(const std::string& why);
  void take(const mission::Action& a, double dt);
  void skip(const std::string& reason, const Eigen::Vector2d& xy);
  void finish(const std::string& cause);
  void reply(const ess_msgs::next_sp_request_t& r, bool repeat);
  Eigen::Vector2d robotXy() const;
  double timed(const std::function<mission::Action()>& f, mission::Action& out);
  void save() const;
  void restore(const std::string& bytes);

  Bus& bus_;
  PlannerConfig cfg_;
  std::string run_dir_;
  Stopwatch stopwatch_;
  mission::MissionCore core_;
  double band_z_min_m_, band_z_max_m_;  ///< the picture's projection band ([nbs] footprint band)
  PlannerCounters n_;

  ScanPoseMatch<sensors::RangeImage> sweeps_;  ///< each sweep with the pose of its own time
  std::optional<std::pair<std::int64_t, Eigen::Isometry3d>> latest_;  ///< the newest LOCALIZATION_POSE
  std::optional<Placed> last_placed_;
  std::optional<Eigen::Vector2d> last_travel_xy_;
  double travel_since_ = 0, travel_trail_ = 0;
  std::vector<Eigen::Vector2d> trail_;

  Await await_ = Await::Nothing;
  mission::Action target_;           ///< the action the core awaits an answer to
  double sp_decision_s_ = 0;         ///< the duration of the next() that chose the SP under way
  std::optional<ess_msgs::next_sp_reply_t> ready_;  ///< the reply for the next request
  std::optional<ess_msgs::next_sp_reply_t> last_reply_;
  bool reply_acted_ = true;          ///< the controller acted on last_reply_ (a new request is a new one)
  int leg_ = 0, scan_leg_ = -1;      ///< requests answered; the leg of the last scan event
  bool sp_scan_due_ = false;
  std::int64_t sp_event_utime_ = 0;
  std::string sp_cause_, last_cause_;
  std::int8_t last_state_ = -1;
  int last_sps_done_ = -1;
  bool eoe_seen_ = false, finished_ = false;
  std::string eoe_cause_;
  std::string stop_reason_;
  std::vector<PlannerSp> sps_;
  std::vector<double> decisions_;
  std::vector<ess_msgs::next_sp_reply_t> replies_;
  bool resumed_ = false;
  mutable long sweeps_since_state_ = 0;  ///< integrated sweeps since planner.state was written
  /// In a lockstep simulation: each SIM_CLOCK tick acknowledged once the messages before it (the
  /// sweeps, the requests) are handled, so the clock waits for the planner's decisions.
  SimTime time_;
};

}  // namespace ess::nodes
