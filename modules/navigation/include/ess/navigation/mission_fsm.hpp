#pragma once
// The high-level mission-state machine of Sec. 3.5.1 / Fig. 3.8: exactly nine states and the
// transitions of issue #14. Pure: it is fed events (with their time) and answers the actions the
// controller process carries out (ask the planner, trigger a scan, send or cancel a goal); every
// transition is recorded with its cause. A snapshot of it is the controller's journal, and a
// machine restored from one continues where it stood (resumeActions()).

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ess::navigation {

enum class MissionState : std::int8_t {
  Idle = 0, Scanning = 1, ReadyToMove = 2, Moving = 3, Stuck = 4, Stopped = 5, GoingBack = 6, Teleop = 7, EndOfExperiment = 8
};
inline constexpr int kMissionStates = 9;
/// "IDLE", "SCANNING", "READY TO MOVE", "MOVING", "STUCK", "STOPPED", "GOING BACK", "TELEOP", "END OF EXPERIMENT".
const char* toString(MissionState s);
/// The state named by toString() (or its number), std::nullopt otherwise.
std::optional<MissionState> missionStateFrom(const std::string& s);

struct MissionConfig {
  bool start_is_sp = true;            ///< the start is a scanning position (IDLE -> SCANNING)
  double reach_timeout_s = 300;       ///< MOVING this long: scan where it stands
  double go_back_timeout_s = 120;     ///< GOING BACK this long: scan where it stands
  double experiment_timeout_s = 7200; ///< then back to the start, END OF EXPERIMENT
  int max_sps = 25;                   ///< scans in all, then back to the start
  void checkValid() const;
};

enum class EventKind {
  Start,        ///< the operator or the process starts the mission (ready)
  ScanDone,     ///< SCAN_DONE (or SCAN_FAILED: `reason` says so)
  ButtonA,      ///< scan finished (operator)
  ButtonB,      ///< resume the paused experiment
  ButtonX,      ///< drive to the start and pause
  ButtonY,      ///< stop; the current position is the target SP
  NextSp,       ///< the planner's next SP (`xy`)
  PlannerDone,  ///< the planner has no next SP (`reason`: e.g. the best gain is under the threshold)
  NavActive,    ///< the navigation confirmed the goal
  NavReached,
  NavFailed,    ///< `reason`; `xy` the first safe checkpoint when `has_xy`
  BaseStopped,  ///< the base stands still
  TeleopIn,     ///< LT held (with the safety)
  TeleopOut,    ///< LT released
  Tick          ///< time passes (timeouts)
};
const char* toString(EventKind k);

struct Event {
  EventKind kind = EventKind::Tick;
  double time_s = 0;
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  bool has_xy = false;
  std::string reason;
};

enum class ActionKind { RequestScan, RequestNextSp, SendGoal, CancelGoal, StopBase };
const char* toString(ActionKind k);

struct Action {
  ActionKind kind;
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};  ///< SendGoal's target
  std::string why;
};

struct Transition {
  double time_s = 0;
  MissionState from = MissionState::Idle, to = MissionState::Idle;
  std::string cause;
};

/// Everything the machine needs to continue (the journal's content).
struct MissionSnapshot {
  MissionState state = MissionState::Idle;
  MissionState before_teleop = MissionState::Idle;
  int sps_done = 0;
  Eigen::Vector2d start{Eigen::Vector2d::Zero()};
  Eigen::Vector2d target{Eigen::Vector2d::Zero()};  ///< the SP, checkpoint or start it drives to
  bool has_target = false;
  Eigen::Vector2d robot{Eigen::Vector2d::Zero()};
  double experiment_start_s = -1;  ///< < 0: not started
  double state_since_s = 0;
  bool paused = false;             ///< END OF EXPERIMENT by button X: B resumes
  std::vector<Eigen::Vector2d> scans;  ///< where it scanned
  std::vector<std::string> scan_notes; ///< why it scanned there ("reached", "reaching timeout", ...)
};

class MissionFsm {
 public:
  MissionFsm(const MissionConfig& cfg, const Eigen::Vector2d& start);
  /// A machine continuing from a journal.
  MissionFsm(const MissionConfig& cfg, const MissionSnapshot& saved);
  /// Handles one event; returns what to do.
  std::vector<Action> handle(const Event& e);
  /// What a machine restored from a journal does first (resend the goal, re-trigger the scan).
  std::vector<Action> resumeActions() const;
  /// The robot's position (the localization's estimate): where it scans when it cannot go on.
  void setRobot(const Eigen::Vector2d& xy) { s_.robot = xy; }
  MissionState state() const { return s_.state; }
  const MissionSnapshot& snapshot() const { return s_; }
  const std::vector<Transition>& transitions() const { return transitions_; }

 private:
  void go(MissionState to, double t, const std::string& cause);
  std::vector<Action> endExperiment(double t, const std::string& cause, bool paused);
  std::vector<Action> actionsToContinue(MissionState st) const;

  MissionConfig cfg_;
  MissionSnapshot s_;
  std::optional<Eigen::Vector2d> checkpoint_;
  std::vector<Transition> transitions_;
};

}  // namespace ess::navigation
