#include "ess/navigation/mission_fsm.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::navigation {

const char* toString(MissionState s) {
  switch (s) {
    case MissionState::Idle: return "IDLE";
    case MissionState::Scanning: return "SCANNING";
    case MissionState::ReadyToMove: return "READY TO MOVE";
    case MissionState::Moving: return "MOVING";
    case MissionState::Stuck: return "STUCK";
    case MissionState::Stopped: return "STOPPED";
    case MissionState::GoingBack: return "GOING BACK";
    case MissionState::Teleop: return "TELEOP";
    case MissionState::EndOfExperiment: return "END OF EXPERIMENT";
  }
  return "?";
}

std::optional<MissionState> missionStateFrom(const std::string& s) {
  for (int i = 0; i < kMissionStates; ++i) {
    const auto st = static_cast<MissionState>(i);
    if (s == toString(st) || s == std::to_string(i)) return st;
  }
  return std::nullopt;
}

const char* toString(EventKind k) {
  switch (k) {
    case EventKind::Start: return "start";
    case EventKind::ScanDone: return "scan done";
    case EventKind::ButtonA: return "button A";
    case EventKind::ButtonB: return "button B";
    case EventKind::ButtonX: return "button X";
    case EventKind::ButtonY: return "button Y";
    case EventKind::NextSp: return "next SP";
    case EventKind::PlannerDone: return "planner done";
    case EventKind::NavActive: return "navigation confirmed";
    case EventKind::NavReached: return "reached";
    case EventKind::NavFailed: return "navigation failed";
    case EventKind::BaseStopped: return "base stopped";
    case EventKind::TeleopIn: return "teleop in";
    case EventKind::TeleopOut: return "teleop out";
    case EventKind::Tick: return "tick";
  }
  return "?";
}

const char* toString(ActionKind k) {
  switch (k) {
    case ActionKind::RequestScan: return "request scan";
    case ActionKind::RequestNextSp: return "request next SP";
    case ActionKind::SendGoal: return "send goal";
    case ActionKind::CancelGoal: return "cancel goal";
    case ActionKind::StopBase: return "stop base";
  }
  return "?";
}

void MissionConfig::checkValid() const {
  if (!(reach_timeout_s > 0) || !(go_back_timeout_s > 0) || !(experiment_timeout_s > 0))
    throw std::invalid_argument("mission: the timeouts must be > 0");
  if (max_sps < 1) throw std::invalid_argument("mission: max_sps must be >= 1");
}

MissionFsm::MissionFsm(const MissionConfig& cfg, const Eigen::Vector2d& start) : cfg_(cfg) {
  cfg_.checkValid();
  s_.start = start;
  s_.robot = start;
}

MissionFsm::MissionFsm(const MissionConfig& cfg, const MissionSnapshot& saved) : cfg_(cfg), s_(saved) {
  cfg_.checkValid();
  if (s_.state == MissionState::Stopped || s_.state == MissionState::GoingBack || s_.state == MissionState::Stuck)
    checkpoint_ = s_.target;
}

void MissionFsm::go(MissionState to, double t, const std::string& cause) {
  transitions_.push_back({t, s_.state, to, cause});
  s_.state = to;
  s_.state_since_s = t;
}

std::vector<Action> MissionFsm::endExperiment(double t, const std::string& cause, bool paused) {
  s_.paused = paused;
  s_.target = s_.start;
  s_.has_target = true;
  go(MissionState::EndOfExperiment, t, cause + ": target = start");
  return {{ActionKind::CancelGoal, {}, cause}, {ActionKind::SendGoal, s_.start, "back to the start"}};
}

std::vector<Action> MissionFsm::actionsToContinue(MissionState st) const {
  switch (st) {
    case MissionState::Scanning: return {{ActionKind::RequestScan, s_.robot, "scan (continued)"}};
    case MissionState::ReadyToMove:
      if (s_.has_target) return {{ActionKind::SendGoal, s_.target, "the target SP (continued)"}};
      return {{ActionKind::RequestNextSp, {}, "the next SP (continued)"}};
    case MissionState::Moving: return {{ActionKind::SendGoal, s_.target, "the target SP (continued)"}};
    case MissionState::Stuck: return {{ActionKind::StopBase, {}, "stuck (continued)"}};
    case MissionState::Stopped:
    case MissionState::GoingBack: return {{ActionKind::SendGoal, s_.target, "the checkpoint (continued)"}};
    case MissionState::EndOfExperiment: return {{ActionKind::SendGoal, s_.start, "back to the start (continued)"}};
    case MissionState::Idle:
    case MissionState::Teleop: return {};
  }
  return {};
}

std::vector<Action> MissionFsm::resumeActions() const {
  return actionsToContinue(s_.state == MissionState::Teleop ? s_.before_teleop : s_.state);
}

std::vector<Action> MissionFsm::handle(const Event& e) {
  const double t = e.time_s;
  const auto st = s_.state;
  const std::string why = e.reason.empty() ? std::string(toString(e.kind)) : std::string(toString(e.kind)) + ": " + e.reason;
  // Any state -> TELEOP, and back to the state it left.
  if (e.kind == EventKind::TeleopIn) {
    if (st == MissionState::Teleop) return {};
    s_.before_teleop = st;
    go(MissionState::Teleop, t, why);
    const bool driving = st == MissionState::Moving || st == MissionState::GoingBack || st == MissionState::Stopped ||
                         st == MissionState::EndOfExperiment || st == MissionState::ReadyToMove;
    if (driving) return {{ActionKind::CancelGoal, {}, "the operator drives"}};
    return {};
  }
  if (st == MissionState::Teleop) {
    if (e.kind != EventKind::TeleopOut) return {};  // the operator has the robot
    go(s_.before_teleop, t, why);
    return actionsToContinue(s_.state);
  }
  if (e.kind == EventKind::TeleopOut) return {};
  // The operator's buttons (with the safety held: the game pad's mapping checks it).
  if (e.kind == EventKind::ButtonX && st != MissionState::Idle && st != MissionState::EndOfExperiment)
    return endExperiment(t, "operator: X (drive to the start and pause)", true);
  if (e.kind == EventKind::ButtonY && st != MissionState::Idle && st != MissionState::Scanning && st != MissionState::EndOfExperiment) {
    s_.target = s_.robot;
    s_.has_target = true;
    go(MissionState::Scanning, t, "operator: Y (stop; the current position is the target SP)");
    s_.scan_notes.push_back("operator Y");
    return {{ActionKind::CancelGoal, {}, "operator Y"}, {ActionKind::StopBase, {}, "operator Y"}, {ActionKind::RequestScan, s_.robot, "operator Y"}};
  }
  const double in_state = t - s_.state_since_s;
  const bool experiment_over = s_.experiment_start_s >= 0 && t - s_.experiment_start_s > cfg_.experiment_timeout_s;
  switch (st) {
    case MissionState::Idle:
      if (e.kind == EventKind::Start || (e.kind == EventKind::ButtonB)) {
        const bool resume = s_.paused;
        s_.paused = false;
        if (s_.experiment_start_s < 0 || !resume) {
          s_.experiment_start_s = t;
          if (!resume) {
            s_.sps_done = 0;
            s_.scans.clear();
            s_.scan_notes.clear();
          }
        }
        s_.has_target = false;
        if (!resume && cfg_.start_is_sp) {
          go(MissionState::Scanning, t, why + " (the start is an SP)");
          s_.scan_notes.push_back("start");
          return {{ActionKind::RequestScan, s_.robot, "scan at the start"}};
        }
        go(MissionState::ReadyToMove, t, why + (resume ? " (resumed)" : " (the start is no SP)"));
        return {{ActionKind::RequestNextSp, {}, "the first SP"}};
      }
      return {};
    case MissionState::Scanning:
      if (e.kind == EventKind::ScanDone || e.kind == EventKind::ButtonA) {
        ++s_.sps_done;
        s_.scans.push_back(s_.robot);
        if (s_.sps_done >= cfg_.max_sps) return endExperiment(t, why + "; maximum SP count " + std::to_string(cfg_.max_sps), false);
        if (experiment_over) return endExperiment(t, why + "; experiment timeout", false);
        s_.has_target = false;
        go(MissionState::ReadyToMove, t, why);
        return {{ActionKind::RequestNextSp, {}, "after scan " + std::to_string(s_.sps_done)}};
      }
      return {};
    case MissionState::ReadyToMove:
      if (e.kind == EventKind::NextSp) {
        s_.target = e.xy;
        s_.has_target = true;
        return {{ActionKind::SendGoal, e.xy, "the planner's next SP"}};
      }
      if (e.kind == EventKind::PlannerDone) return endExperiment(t, why, false);
      if (e.kind == EventKind::NavActive && s_.has_target) {
        go(MissionState::Moving, t, why);
        return {};
      }
      if (e.kind == EventKind::NavFailed && s_.has_target) {
        // The SP cannot be driven to: the planner is asked for another (it learns it failed).
        s_.has_target = false;
        return {{ActionKind::RequestNextSp, {}, "the goal was refused: " + e.reason}};
      }
      if (e.kind == EventKind::Tick && experiment_over) return endExperiment(t, "experiment timeout", false);
      return {};
    case MissionState::Moving:
      if (e.kind == EventKind::NavReached) {
        go(MissionState::Scanning, t, why);
        s_.scan_notes.push_back("reached");
        return {{ActionKind::RequestScan, s_.robot, "at the SP"}};
      }
      if (e.kind == EventKind::NavFailed) {
        if (e.has_xy) checkpoint_ = e.xy;
        else checkpoint_.reset();
        go(MissionState::Stuck, t, why);
        return {{ActionKind::StopBase, {}, "cannot move"}};
      }
      if (e.kind == EventKind::Tick && experiment_over) return endExperiment(t, "experiment timeout", false);
      if (e.kind == EventKind::Tick && in_state > cfg_.reach_timeout_s) {
        go(MissionState::Scanning, t, "reaching timeout: scanning where it stands");
        s_.scan_notes.push_back("reaching timeout");
        return {{ActionKind::CancelGoal, {}, "reaching timeout"}, {ActionKind::RequestScan, s_.robot, "reaching timeout"}};
      }
      return {};
    case MissionState::Stuck:
      if (e.kind == EventKind::BaseStopped) {
        const bool had = checkpoint_.has_value();
        s_.target = had ? *checkpoint_ : s_.start;
        s_.has_target = true;
        checkpoint_ = s_.target;
        go(MissionState::Stopped, t, why + (had ? "; target = the first safe checkpoint" : "; no checkpoint: target = the start"));
        return {{ActionKind::SendGoal, s_.target, "back to the checkpoint"}};
      }
      return {};
    case MissionState::Stopped:
      if (e.kind == EventKind::NavActive) {
        go(MissionState::GoingBack, t, why);
        return {};
      }
      if (e.kind == EventKind::NavFailed) {
        go(MissionState::Scanning, t, why + "; cannot go back: scanning where it stands");
        s_.scan_notes.push_back("cannot go back");
        return {{ActionKind::RequestScan, s_.robot, "cannot go back"}};
      }
      return {};
    case MissionState::GoingBack:
      if (e.kind == EventKind::NavReached || e.kind == EventKind::NavFailed || (e.kind == EventKind::Tick && in_state > cfg_.go_back_timeout_s)) {
        const std::string c = e.kind == EventKind::Tick ? std::string("going-back timeout") : why;
        if (e.kind == EventKind::Tick) {
          go(MissionState::Scanning, t, c + ": scanning where it stands");
          s_.scan_notes.push_back("going-back timeout");
          return {{ActionKind::CancelGoal, {}, c}, {ActionKind::RequestScan, s_.robot, c}};
        }
        go(MissionState::Scanning, t, c);
        s_.scan_notes.push_back("checkpoint");
        return {{ActionKind::RequestScan, s_.robot, "at the checkpoint"}};
      }
      return {};
    case MissionState::EndOfExperiment:
      if (e.kind == EventKind::NavReached || e.kind == EventKind::NavFailed) {
        // A failed way back is said as it is: the robot is not at the start.
        const std::string where = e.kind == EventKind::NavFailed
                                      ? " (not at the start: " + std::to_string(static_cast<int>(std::lround((s_.robot - s_.start).norm() * 100))) + " cm from it)"
                                      : " (at the start)";
        go(MissionState::Idle, t, why + (s_.paused ? " (paused: B resumes)" : where));
        s_.has_target = false;
        return {};
      }
      return {};
    case MissionState::Teleop: return {};
  }
  return {};
}

}  // namespace ess::navigation
