#pragma once
// ess-controller's node (issue #14): the mission-state machine of Sec. 3.5.1 / Fig. 3.8
// (navigation::MissionFsm) on the bus. It asks the planner for the next SP (NEXT_SP_REQUEST /
// NEXT_SP_REPLY), sends it to the navigation (NAV_GOAL, NAV_COMMAND) and follows NAV_STATUS,
// triggers the Leica (SCAN_REQUEST, SCAN_DONE / SCAN_FAILED), reads the operator's game pad
// (TELEOP, through navigation::GamepadMapper: RT safety, LT teleop, A B X Y, Start clears the
// navigation's map), the base's BASE_STATE and the robot's LOCALIZATION_POSE (never the ground
// truth). It publishes MISSION_STATE on every transition and once a second, logs every
// transition with its cause, and writes its journal (atomically) after each: a controller
// started on an existing journal continues from it.

#include <ess_msgs/nav_goal_t.hpp>
#include "ess/navigation/gamepad.hpp"
#include "ess/navigation/mission_fsm.hpp"
#include "ess/nodes/bus.hpp"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ess::nodes {

struct ControllerConfig {
  navigation::MissionConfig mission;
  navigation::GamepadConfig pad;
  std::string journal_path;        ///< "" : no journal
  bool autostart = true;           ///< Start once a LOCALIZATION_POSE arrived (else start() or button B)
  double goal_tolerance_m = 0.3;   ///< NAV_GOAL's tolerance
  double stopped_v_mps = 0.01;     ///< the base counts as stopped at or below this speed (the Leica's moving_v_mps)
  double stopped_w_radps = 0.01;   ///< and at or below this turn rate (the Leica's moving_w_radps)
  double stop_wait_s = 3.0;        ///< a scan is asked once the base stands still, or after this long anyway
  double state_period_s = 1.0;     ///< MISSION_STATE period
  double retry_s = 3.0;            ///< a request (next SP, scan) not answered in this long is sent again; so is a goal NAV_STATUS is silent about
  int scan_retries = 3;            ///< a refused scan is asked again this often, then counted as done (noted)
  /// Where the time comes from ([clock] source): SIM_CLOCK or the steady clock (the field).
  NodeClockConfig clock;
  void checkValid() const;
};

/// The journal's text (JSON) for a snapshot and the ids the controller has used.
std::string formatJournal(const navigation::MissionSnapshot& s, std::int64_t next_id);
/// A snapshot read back; throws ess::ParseError naming `path` on a bad journal.
navigation::MissionSnapshot parseJournal(const std::string& text, const std::string& path, std::int64_t& next_id);

class ControllerNode {
 public:
  /// `start`: where the experiment starts (and ends).
  /// `wall_now`: the clock read when cfg.clock is the wall clock (default the steady clock; tests).
  ControllerNode(Bus& bus, ControllerConfig cfg, const Eigen::Vector2d& start, WallTime::NowFn wall_now = {});
  ControllerNode(const ControllerNode&) = delete;
  ControllerNode& operator=(const ControllerNode&) = delete;
  /// The Start event (the process's --start, or autostart).
  void start();
  /// The node's clock (the process's loop polls it).
  NodeTime& time() { return *time_; }
  const NodeTime& time() const { return *time_; }
  navigation::MissionState state() const { return fsm_.state(); }
  const navigation::MissionFsm& fsm() const { return fsm_; }
  bool resumed() const { return resumed_; }
  /// This run's transitions with their time (the node's clock).
  const std::vector<navigation::Transition>& transitions() const { return fsm_.transitions(); }
  /// The mission-state timeline of this run as a PNG (OpenCV), written atomically.
  void writeTimeline(const std::string& path) const;

 private:
  void handle(const navigation::Event& e);
  void apply(const std::vector<navigation::Action>& actions);
  void onTick(std::int64_t utime);
  void publishState();
  void saveJournal();
  double nowS() const;
  navigation::Event event(navigation::EventKind k, const std::string& reason = "") const;

  Bus& bus_;
  ControllerConfig cfg_;
  bool resumed_ = false;      // (before fsm_: its initializer sets them from the journal)
  std::int64_t next_id_ = 1;
  std::unique_ptr<NodeTime> time_;
  navigation::MissionFsm fsm_;
  navigation::GamepadMapper pad_;
  bool resume_done_ = false, have_pose_ = false, started_ = false, base_moving_ = true;
  std::int64_t goal_id_ = -1, scan_id_ = -1, sp_request_id_ = -1;
  double scan_sent_s_ = -1, sp_sent_s_ = -1, last_state_pub_s_ = -1e9;
  // The goal under way and when NAV_STATUS last spoke of it: silent for retry_s (a navigation that
  // restarted knows no goal), it is sent again.
  ess_msgs::nav_goal_t goal_{};
  double goal_heard_s_ = -1;
  int goal_resends_ = 0;
  int scan_tries_ = 0;
  NewestOnly pose_order_, base_order_;  // late LOCALIZATION_POSE / BASE_STATE are stale
  bool scan_waiting_ = false;  // the scan is asked for once the base stands still (or after stop_wait_s)
  double scan_wait_since_s_ = -1;
  void sendScanRequest();
  std::string last_result_ = "start";
  std::size_t logged_ = 0;
};

/// The timeline picture: one row per state, the time spent in each as bars, transitions marked.
/// `time_kind` names the clock in the title ("simulated", "wall-clock").
void drawMissionTimeline(const std::vector<navigation::Transition>& transitions, double end_s, const std::string& path,
                         const std::string& time_kind = "simulated");

}  // namespace ess::nodes
