// The controller driving the simulated platform over memq:// (issue #14): a corridor blocked after
// the goal is accepted gives FAILED (blocked) -> STUCK -> STOPPED -> GOING BACK to the first safe
// checkpoint -> SCANNING, then the planner has nothing left -> END OF EXPERIMENT -> IDLE at the
// start; the controller's restart from its journal; every game-pad button and the RT safety from
// a recorded joystick event stream; teleop overriding an autonomous command.
#include "nav_rig.hpp"

#include "ess/nodes/controller.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/nodes/teleop.hpp"

#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/next_sp_reply_t.hpp>
#include <ess_msgs/next_sp_request_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_request_t.hpp>

#include <ess_msgs/scan_failed_t.hpp>

#include <gtest/gtest.h>

#include <filesystem>

using namespace ess;
using M = navigation::MissionState;
using S = ess_msgs::nav_status_t;

namespace {

/// TEST FIXTURE standing in for the online planner (issue #15): replies the SPs of a list, then
/// DONE ("best gain under the threshold").
class PlannerStandIn {
 public:
  PlannerStandIn(nodes::Bus& bus, std::vector<Eigen::Vector2d> sps) : bus_(bus), sps_(std::move(sps)) {
    bus_.subscribe<ess_msgs::next_sp_request_t>(msgs::kNextSpRequest, [this](const ess_msgs::next_sp_request_t& r) {
      requests.push_back(r);
      ess_msgs::next_sp_reply_t m;
      m.version = m.kVersion;
      m.utime = r.utime;
      m.request_id = r.request_id;
      if (next_ < sps_.size()) {
        m.status = m.GO;
        m.x_m = sps_[next_].x();
        m.y_m = sps_[next_].y();
        m.gain = 100.0 / static_cast<double>(next_ + 1);
        ++next_;
      } else {
        m.status = m.DONE;
        m.x_m = m.y_m = m.gain = 0;
        m.reason = "best gain under the threshold";
      }
      bus_.publish(msgs::kNextSpReply, m);
    });
  }
  std::vector<ess_msgs::next_sp_request_t> requests;

 private:
  nodes::Bus& bus_;
  std::vector<Eigen::Vector2d> sps_;
  std::size_t next_ = 0;
};

world::Scene corridor(bool blocked) {
  auto s = test::smallHall(false);
  s.hall.x_min_m = -8;
  s.hall.x_max_m = 8;
  s.shell = world::buildHallShell(s.hall);
  test::addBox(s, "wall_north", {-2, 1.2, 0}, {2, 4, 2});
  test::addBox(s, "wall_south", {-2, -4, 0}, {2, -1.2, 2});
  if (blocked) test::addBox(s, "pallet", {0, -1.2, 0}, {0.4, 1.2, 1.0});
  return s;
}

bool took(const std::vector<navigation::Transition>& tr, M a, M b) {
  for (const auto& t : tr)
    if (t.from == a && t.to == b) return true;
  return false;
}

}  // namespace

TEST(MissionRunTest, BlockedCorridorGivesStuckStoppedGoingBackAndTheRunEndsAtTheStart) {
  const auto open = corridor(false), blocked = corridor(true);
  test::NavRig rig(open, {-6, 0, 0}, &blocked);
  test::TempDir dir;
  sim::MeshScene mesh = sim::MeshScene::fromScene(blocked);
  nodes::SimScanBackend backend(mesh, sim::ScanSpec::terrestrial(6.0));
  nodes::LeicaConfig lc;
  lc.duration_s = 8.0;  // longer than the controller's retry_s: its progress answers the request
  lc.out_dir = dir / "scans";
  nodes::LeicaNode leica(rig.bus, lc, backend);
  PlannerStandIn planner(rig.bus, {{6, 0}});
  int busy = 0, moving = 0;
  rig.bus.subscribe<ess_msgs::scan_failed_t>(msgs::kScanFailed, [&](const ess_msgs::scan_failed_t& f) {
    busy += f.code == ess_msgs::scan_failed_t::BUSY;
    moving += f.code == ess_msgs::scan_failed_t::MOVING;
  });
  nodes::ControllerConfig cc;
  cc.journal_path = dir / "journal.json";
  nodes::ControllerNode ctl(rig.bus, cc, {-6, 0});
  std::vector<ess_msgs::mission_state_t> states;
  rig.bus.subscribe<ess_msgs::mission_state_t>(msgs::kMissionState, [&](const ess_msgs::mission_state_t& m) { states.push_back(m); });
  bool switched = false;
  for (int k = 0; k < 100 * 240 && !(ctl.state() == M::Idle && switched && k > 100); ++k) {
    rig.step();
    if (!switched && ctl.state() == M::Moving && rig.husky->base().state().gt_pose.x() > -3.5) {
      rig.switchable->second = true;  // the corridor is blocked after the goal was accepted, 2.5 m into the drive
      switched = true;
    }
  }
  const auto& tr = ctl.transitions();
  std::string seq;
  for (const auto& t : tr) seq += std::string(navigation::toString(t.to)) + " (" + t.cause + ") @" + std::to_string(t.time_s) + "\n";
  EXPECT_TRUE(took(tr, M::Idle, M::Scanning)) << seq;
  EXPECT_TRUE(took(tr, M::Scanning, M::ReadyToMove)) << seq;
  EXPECT_TRUE(took(tr, M::ReadyToMove, M::Moving)) << seq;
  EXPECT_TRUE(took(tr, M::Moving, M::Stuck)) << seq;
  EXPECT_TRUE(took(tr, M::Stuck, M::Stopped)) << seq;
  EXPECT_TRUE(took(tr, M::Stopped, M::GoingBack)) << seq;
  EXPECT_TRUE(took(tr, M::GoingBack, M::Scanning)) << seq;
  EXPECT_TRUE(took(tr, M::ReadyToMove, M::EndOfExperiment)) << seq;
  EXPECT_TRUE(took(tr, M::EndOfExperiment, M::Idle)) << seq;
  EXPECT_EQ(ctl.state(), M::Idle) << seq;
  EXPECT_EQ(busy, 0) << "a scan under way was asked for again";
  EXPECT_EQ(moving, 0) << "a scan was asked for before the base stood still";
  bool failed_blocked = false;
  for (const auto& s : rig.status)
    if (s.state == S::FAILED && s.reason == S::REASON_BLOCKED) {
      failed_blocked = true;
      EXPECT_TRUE(s.has_checkpoint);
      EXPECT_LT(s.checkpoint_x_m, -2.5);  // behind the robot, before the corridor
    }
  EXPECT_TRUE(failed_blocked);
  EXPECT_EQ(rig.husky->collisions(), 0u);
  EXPECT_LT((rig.husky->base().state().gt_pose.head<2>() - Eigen::Vector2d(-6, 0)).norm(), 0.5);  // back at the start
  EXPECT_EQ(ctl.fsm().snapshot().sps_done, 2);  // at the start and at the checkpoint
  EXPECT_EQ(leica.done(), 2u);
  ASSERT_FALSE(states.empty());
  EXPECT_EQ(states.back().state, +ess_msgs::mission_state_t::IDLE);
  EXPECT_TRUE(std::filesystem::exists(dir / "journal.json"));
  // The timeline picture of this run (kept under ESS_NAV_TIMELINE when set, for the docs).
  const std::string png = std::getenv("ESS_NAV_TIMELINE") ? std::getenv("ESS_NAV_TIMELINE") : dir / "timeline.png";
  ctl.writeTimeline(png);
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
}

// Found by a resume test (issue #16): killed while SCANNING, the journal lost why the robot
// scanned there (the note comes at SCANNING, the scan's position at its end); a restarted
// controller then recorded the scan with an empty note.
TEST(ControllerJournal, TheNoteOfTheScanUnderWaySurvivesARestart) {
  navigation::MissionSnapshot s;
  s.state = navigation::MissionState::Scanning;
  s.sps_done = 2;
  s.scans = {{0, 0}, {4, 1}};
  s.scan_notes = {"start", "reached", "reached"};  // the third: the scan under way
  std::int64_t next_id = 0;
  const auto back = nodes::parseJournal(nodes::formatJournal(s, 9), "j.json", next_id);
  EXPECT_EQ(back.scan_notes, s.scan_notes);
  EXPECT_EQ(back.scans.size(), 2u);
  EXPECT_EQ(next_id, 9);
}
