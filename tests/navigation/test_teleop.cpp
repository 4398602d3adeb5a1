// The controller and the game pad from recorded inputs over memq:// (issue #14): each button and
// the RT safety from a recorded joystick event stream (the bytes /dev/input/js* gives), TELEOP in
// and out, teleop overriding an autonomous command at the base, the pad disappearing, and the
// controller's restart from its journal. The navigation and the planner are stand-ins here.
#include "../lcm/rigs.hpp"
#include "ess/nodes/controller.hpp"
#include "ess/nodes/teleop.hpp"

#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/nav_status_t.hpp>
#include <ess_msgs/next_sp_reply_t.hpp>
#include <ess_msgs/next_sp_request_t.hpp>
#include <ess_msgs/scan_request_t.hpp>
#include <ess_msgs/teleop_t.hpp>

#include <gtest/gtest.h>

using namespace ess;
using M = navigation::MissionState;
namespace xbox = navigation::xbox;

namespace {

struct Recorded {
  std::vector<std::uint8_t> bytes;
  void add(std::uint32_t ms, std::uint8_t type, int number, int value) {
    const auto b = navigation::encodeJsEvent({ms, static_cast<std::int16_t>(value), type, static_cast<std::uint8_t>(number)});
    bytes.insert(bytes.end(), b.begin(), b.end());
  }
  void axis(std::uint32_t ms, int n, int v) { add(ms, navigation::kJsAxis, n, v); }
  void click(std::uint32_t ms, int b) {
    add(ms, navigation::kJsButton, b, 1);
    add(ms + 100, navigation::kJsButton, b, 0);
  }
};

/// Stand-ins: the planner replies SPs along +x; the navigation confirms every goal (ACTIVE),
/// reports REACHED when told and, as ess-nav, stops the base when its goal is cancelled.
struct ControllerRig : test::Rig {
  nodes::HuskySim husky;
  std::vector<ess_msgs::nav_goal_t> goals;
  std::vector<ess_msgs::nav_command_t> nav_cmds;
  std::vector<ess_msgs::scan_request_t> scans;
  std::vector<ess_msgs::teleop_t> pads;
  std::vector<ess_msgs::velocity_cmd_t> teleop_cmds;
  int sp = 0;
  bool nav_cmd_on = false;  ///< an autonomous CMD_VEL (-0.3 m/s) every tick
  ControllerRig() : husky(bus, test::exactHusky({0, 0, 0}), nodes::CollisionMap::box(-50, 50, -50, 50)) {
    bus.subscribe<ess_msgs::nav_goal_t>(msgs::kNavGoal, [this](const ess_msgs::nav_goal_t& g) {
      goals.push_back(g);
      status(g.goal_id, ess_msgs::nav_status_t::ACTIVE);
    });
    bus.subscribe<ess_msgs::nav_command_t>(msgs::kNavCommand, [this](const ess_msgs::nav_command_t& c) {
      nav_cmds.push_back(c);
      if (c.command == c.CANCEL && !nav_cmd_on) {  // as ess-nav: a cancelled goal stops the base
        bridge::VelocityCommand stop;
        stop.utime = clock.nowUs();
        stop.source = "nav";
        bus.publish(msgs::kCmdVel, bridge::toLcm(stop));
      }
    });
    bus.subscribe<ess_msgs::scan_request_t>(msgs::kScanRequest, [this](const ess_msgs::scan_request_t& r) { scans.push_back(r); });
    bus.subscribe<ess_msgs::teleop_t>(msgs::kTeleop, [this](const ess_msgs::teleop_t& t) { pads.push_back(t); });
    bus.subscribe<ess_msgs::velocity_cmd_t>(msgs::kCmdVel, [this](const ess_msgs::velocity_cmd_t& c) {
      if (c.source == "teleop") teleop_cmds.push_back(c);
    });
    bus.subscribe<ess_msgs::next_sp_request_t>(msgs::kNextSpRequest, [this](const ess_msgs::next_sp_request_t& r) {
      ess_msgs::next_sp_reply_t m;
      m.version = m.kVersion;
      m.utime = r.utime;
      m.request_id = r.request_id;
      m.status = m.GO;
      m.x_m = 3.0 * ++sp;
      m.y_m = 0;
      m.gain = 1;
      bus.publish(msgs::kNextSpReply, m);
    });
  }
  void status(std::int64_t id, std::int8_t state) {
    ess_msgs::nav_status_t s{};
    s.version = s.kVersion;
    s.utime = clock.nowUs();
    s.goal_id = id;
    s.state = state;
    s.message = "stand-in";
    bus.publish(msgs::kNavStatus, s);
  }
  void pose() {
    bridge::PoseWithCov p;
    p.utime = clock.nowUs();
    p.pose = bridge::fromPlanar(husky.base().state().gt_pose.x(), husky.base().state().gt_pose.y(), husky.base().state().gt_pose.z());
    bus.publish(msgs::kLocalizationPose, bridge::toLcm(p));
  }
  void run(double seconds) {
    for (int k = 0; k < static_cast<int>(seconds * 100); ++k) {
      pose();
      if (nav_cmd_on) {
        bridge::VelocityCommand c;
        c.utime = clock.nowUs();
        c.source = "nav";
        c.v_mps = -0.3;
        bus.publish(msgs::kCmdVel, bridge::toLcm(c));
      }
      tick();
    }
  }
  /// Runs until the simulated time `t_s`.
  void until(double t_s) { run(t_s - clock.nowUs() * 1e-6); }
};

}  // namespace

TEST(TeleopTest, EachButtonAndTheSafetyFromARecordedJoystickStream) {
  Recorded r;
  for (int a = 0; a < xbox::kAxes; ++a) r.add(0, navigation::kJsAxis | navigation::kJsInit, a, (a == xbox::kLT || a == xbox::kRT) ? -32767 : 0);
  r.click(500, xbox::kA);            // without the safety: ignored
  r.axis(1000, xbox::kRT, 32767);    // RT held
  r.click(1200, xbox::kA);           // SCANNING -> READY TO MOVE (-> MOVING: stand-ins)
  r.axis(2000, xbox::kLT, 32767);    // LT: stop, TELEOP
  r.add(2200, navigation::kJsButton, xbox::kLB, 1);
  r.axis(2200, xbox::kLeftY, -32767);  // drive forward
  r.add(3500, navigation::kJsButton, xbox::kLB, 0);  // release: stop
  r.axis(3500, xbox::kLeftY, 0);
  r.axis(4000, xbox::kLT, -32767);   // autonomous again: back to MOVING
  r.click(4500, xbox::kStart);       // clear the navigation's map
  r.click(7000, xbox::kY);           // stop, scan here
  r.click(7500, xbox::kA);           // scan finished
  r.click(8000, xbox::kX);           // to the start and pause
  r.click(9000, xbox::kB);           // resume
  r.axis(9500, xbox::kRT, -32767);   // the safety let go
  r.click(9700, xbox::kX);           // ignored
  nodes::RecordedPadStream stream(r.bytes, true);
  ControllerRig rig;
  nodes::ControllerNode ctl(rig.bus, nodes::ControllerConfig{}, {0, 0});
  nodes::TeleopNode teleop(rig.bus, nodes::TeleopConfig{}, stream);
  rig.nav_cmd_on = true;
  rig.until(0.9);
  EXPECT_EQ(ctl.state(), M::Scanning);  // autostart at an SP; A without RT did nothing
  rig.until(1.9);
  EXPECT_EQ(ctl.state(), M::Moving);
  const double v_nav = rig.husky.base().state().v_mps;
  EXPECT_NEAR(v_nav, -0.3, 1e-6);  // the base obeys the autonomy
  rig.until(2.15);
  EXPECT_EQ(ctl.state(), M::Teleop);
  ASSERT_FALSE(rig.nav_cmds.empty());
  EXPECT_EQ(rig.nav_cmds.back().command, +ess_msgs::nav_command_t::CANCEL);  // the operator drives
  EXPECT_NEAR(rig.husky.base().state().v_mps, 0.0, 1e-6);  // LT: stopped, although the autonomy commands -0.3
  rig.until(3.4);
  EXPECT_NEAR(rig.husky.base().state().v_mps, 0.5, 1e-6);  // teleop overrides the autonomous command
  EXPECT_GT(rig.husky.commandsOverridden(), 50u);
  rig.until(3.9);
  EXPECT_NEAR(rig.husky.base().state().v_mps, 0.0, 1e-6);  // released: stopped
  const auto goals_before = rig.goals.size();
  rig.until(4.2);
  EXPECT_EQ(ctl.state(), M::Moving);  // back to the state it left
  EXPECT_EQ(rig.goals.size(), goals_before + 1);  // its goal sent again
  rig.until(5.5);
  EXPECT_NEAR(rig.husky.base().state().v_mps, -0.3, 1e-6);  // teleop's priority expired: the autonomy drives again
  ASSERT_FALSE(rig.nav_cmds.empty());
  EXPECT_EQ(rig.nav_cmds.back().command, +ess_msgs::nav_command_t::CLEAR_MAP);
  rig.nav_cmd_on = false;
  const auto scans_before = rig.scans.size();
  rig.until(7.3);
  EXPECT_EQ(ctl.state(), M::Scanning);  // Y
  EXPECT_EQ(rig.scans.size(), scans_before + 1);
  rig.until(7.8);
  EXPECT_EQ(ctl.state(), M::Moving);  // A, next SP, confirmed
  rig.until(8.3);
  EXPECT_EQ(ctl.state(), M::EndOfExperiment);  // X
  EXPECT_EQ(rig.goals.back().x_m, 0.0);
  rig.status(rig.goals.back().goal_id, ess_msgs::nav_status_t::REACHED);
  rig.bus.drain();
  EXPECT_EQ(ctl.state(), M::Idle);
  EXPECT_TRUE(ctl.fsm().snapshot().paused);
  rig.until(9.3);
  EXPECT_EQ(ctl.state(), M::Moving);  // B resumed (READY TO MOVE -> MOVING with the stand-ins)
  rig.until(11.0);
  EXPECT_EQ(ctl.state(), M::Moving);  // X without the safety: ignored
  // The stream ended: the pad is gone, a last zero command and an empty TELEOP.
  EXPECT_TRUE(teleop.padLost());
  ASSERT_FALSE(rig.pads.empty());
  EXPECT_EQ(rig.pads.back().num_buttons, 0);
}

TEST(TeleopTest, ControllerContinuesFromItsJournalAfterARestart) {
  test::TempDir dir;
  nodes::ControllerConfig cc;
  cc.journal_path = dir / "journal.json";
  ControllerRig rig;
  Eigen::Vector2d target;
  {
    // Each controller on its own Bus (of the same memq:// LCM): a Bus unsubscribes its handlers
    // when it goes, so that a dead controller is never called.
    nodes::Bus abus(rig.lcm, "controller-a");
    nodes::ControllerNode a(abus, cc, {0, 0});
    rig.run(0.5);
    ASSERT_EQ(a.state(), M::Scanning);
    ess_msgs::scan_done_t d{};
    d.version = d.kVersion;
    d.utime = rig.clock.nowUs();
    d.request_id = rig.scans.back().request_id;
    d.path = "/x.ply";
    d.sensor_orientation[0] = 1;
    rig.bus.publish(msgs::kScanDone, d);
    rig.run(0.5);
    ASSERT_EQ(a.state(), M::Moving);
    target = a.fsm().snapshot().target;
  }  // the controller dies while MOVING
  const auto goals_before = rig.goals.size();
  nodes::Bus bbus(rig.lcm, "controller-b");
  nodes::ControllerNode b(bbus, cc, {0, 0});
  EXPECT_TRUE(b.resumed());
  EXPECT_EQ(b.state(), M::Moving);
  EXPECT_EQ(b.fsm().snapshot().sps_done, 1);
  rig.run(0.2);
  ASSERT_EQ(rig.goals.size(), goals_before + 1);  // the goal sent again
  EXPECT_EQ(rig.goals.back().x_m, target.x());
  EXPECT_GT(rig.goals.back().goal_id, rig.goals[goals_before - 1].goal_id);  // ids do not repeat
  rig.status(rig.goals.back().goal_id, ess_msgs::nav_status_t::REACHED);
  rig.bus.drain();
  EXPECT_EQ(b.state(), M::Scanning);
  // A journal that does not parse names its file.
  test::writeText(dir / "bad.json", "{\"format\": 3}");
  nodes::ControllerConfig bad = cc;
  bad.journal_path = dir / "bad.json";
  try {
    nodes::Bus cbus(rig.lcm, "controller-c");
    nodes::ControllerNode c(cbus, bad, {0, 0});
    FAIL() << "accepted a bad journal";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
  }
}
