// The mission-state machine of Fig. 3.8 from recorded inputs: every transition of issue #14, the
// actions it asks for, TELEOP in and out of each state, and the restart from its journal.
#include "ess/navigation/gamepad.hpp"
#include "ess/navigation/mission_fsm.hpp"

#include <gtest/gtest.h>

#include <set>

using namespace ess::navigation;
using K = EventKind;
using M = MissionState;

namespace {
Event ev(K k, double t, std::string reason = "", Eigen::Vector2d xy = Eigen::Vector2d::Zero(), bool has_xy = false) {
  Event e;
  e.kind = k;
  e.time_s = t;
  e.reason = std::move(reason);
  e.xy = xy;
  e.has_xy = has_xy;
  return e;
}
bool has(const std::vector<Action>& a, ActionKind k) {
  for (const auto& x : a)
    if (x.kind == k) return true;
  return false;
}
MissionConfig cfg() {
  MissionConfig c;
  c.reach_timeout_s = 100;
  c.go_back_timeout_s = 50;
  c.experiment_timeout_s = 10000;
  c.max_sps = 10;
  return c;
}
}  // namespace

TEST(MissionFsmTest, EveryTransitionFromRecordedInputs) {
  MissionFsm f(cfg(), {0, 0});
  std::set<std::pair<int, int>> seen;
  auto step = [&](const Event& e, M expect) {
    const auto before = f.transitions().size();
    const auto a = f.handle(e);
    EXPECT_EQ(f.state(), expect) << toString(e.kind) << " at " << e.time_s;
    for (auto k = before; k < f.transitions().size(); ++k) {
      seen.insert({static_cast<int>(f.transitions()[k].from), static_cast<int>(f.transitions()[k].to)});
      EXPECT_FALSE(f.transitions()[k].cause.empty());
    }
    return a;
  };
  EXPECT_TRUE(has(step(ev(K::Start, 0), M::Scanning), ActionKind::RequestScan));  // IDLE -> SCANNING (start is an SP)
  EXPECT_TRUE(has(step(ev(K::ScanDone, 10), M::ReadyToMove), ActionKind::RequestNextSp));
  EXPECT_TRUE(has(step(ev(K::NextSp, 11, "", {5, 0}, true), M::ReadyToMove), ActionKind::SendGoal));
  step(ev(K::NavActive, 12), M::Moving);                       // the navigation's confirmation
  EXPECT_TRUE(has(step(ev(K::NavReached, 20), M::Scanning), ActionKind::RequestScan));
  step(ev(K::ButtonA, 30), M::ReadyToMove);                    // A: scan finished
  step(ev(K::NextSp, 31, "", {9, 0}, true), M::ReadyToMove);
  step(ev(K::NavActive, 32), M::Moving);
  const auto tmo = step(ev(K::Tick, 32 + 101), M::Scanning);   // reaching timeout: scan where it stands
  EXPECT_TRUE(has(tmo, ActionKind::CancelGoal));
  EXPECT_TRUE(has(tmo, ActionKind::RequestScan));
  step(ev(K::ScanDone, 140), M::ReadyToMove);
  step(ev(K::NextSp, 141, "", {9, 5}, true), M::ReadyToMove);
  step(ev(K::NavActive, 142), M::Moving);
  EXPECT_TRUE(has(step(ev(K::NavFailed, 150, "blocked", {7, 0}, true), M::Stuck), ActionKind::StopBase));
  const auto back = step(ev(K::BaseStopped, 151), M::Stopped);  // the first safe checkpoint becomes the target
  ASSERT_TRUE(has(back, ActionKind::SendGoal));
  EXPECT_EQ(back.back().xy, Eigen::Vector2d(7, 0));
  step(ev(K::NavActive, 152), M::GoingBack);
  step(ev(K::NavReached, 160), M::Scanning);                   // at the checkpoint
  step(ev(K::ScanDone, 170), M::ReadyToMove);
  step(ev(K::NextSp, 171, "", {2, 2}, true), M::ReadyToMove);
  step(ev(K::NavActive, 172), M::Moving);
  step(ev(K::NavFailed, 180, "stuck"), M::Stuck);
  step(ev(K::BaseStopped, 181), M::Stopped);                   // no checkpoint: the start
  EXPECT_EQ(f.snapshot().target, Eigen::Vector2d(0, 0));
  step(ev(K::NavActive, 182), M::GoingBack);
  step(ev(K::Tick, 182 + 51), M::Scanning);                     // going-back timeout
  // TELEOP from a state and back to it.
  const auto in = step(ev(K::TeleopIn, 240), M::Teleop);
  step(ev(K::ScanDone, 241), M::Teleop);                       // the operator has the robot: ignored
  step(ev(K::TeleopOut, 242), M::Scanning);
  step(ev(K::ScanDone, 250), M::ReadyToMove);                  // scans at the start, 20, 133, 160, 233
  EXPECT_EQ(f.snapshot().sps_done, 5);
  // The planner has nothing left (the best gain under the threshold): back to the start.
  EXPECT_TRUE(has(step(ev(K::PlannerDone, 251, "best gain under the threshold"), M::EndOfExperiment), ActionKind::SendGoal));
  step(ev(K::NavActive, 252), M::EndOfExperiment);
  step(ev(K::NavReached, 260), M::Idle);                       // IDLE at the start
  step(ev(K::Start, 300), M::Scanning);                        // started again
  EXPECT_EQ(f.snapshot().sps_done, 0);
  // Maximum SP count.
  MissionConfig c2 = cfg();
  c2.max_sps = 1;
  MissionFsm g(c2, {0, 0});
  g.handle(ev(K::Start, 0));
  EXPECT_TRUE(has(g.handle(ev(K::ScanDone, 1)), ActionKind::SendGoal));
  EXPECT_EQ(g.state(), M::EndOfExperiment);
  EXPECT_NE(g.transitions().back().cause.find("maximum SP count"), std::string::npos);
  // Experiment timeout while moving; a start that is no SP.
  MissionConfig c3 = cfg();
  c3.start_is_sp = false;
  c3.experiment_timeout_s = 50;
  MissionFsm h(c3, {1, 1});
  EXPECT_TRUE(has(h.handle(ev(K::Start, 0)), ActionKind::RequestNextSp));
  EXPECT_EQ(h.state(), M::ReadyToMove);  // IDLE -> READY TO MOVE
  h.handle(ev(K::NextSp, 1, "", {3, 3}, true));
  h.handle(ev(K::NavActive, 2));
  h.handle(ev(K::Tick, 51));
  EXPECT_EQ(h.state(), M::EndOfExperiment);
  EXPECT_EQ(h.snapshot().target, Eigen::Vector2d(1, 1));
  // The way back fails: IDLE, and the cause says the robot is not at the start.
  h.handle(ev(K::NavFailed, 60, "stuck"));
  EXPECT_EQ(h.state(), M::Idle);
  EXPECT_NE(h.transitions().back().cause.find("not at the start"), std::string::npos) << h.transitions().back().cause;
  // Every pair of the transitions was taken (TELEOP from SCANNING above; below from the others).
  for (auto p : {std::pair{0, 1}, {1, 2}, {2, 3}, {3, 1}, {3, 4}, {4, 5}, {5, 6}, {6, 1}, {1, 7}, {7, 1}, {2, 8}, {8, 0}})
    EXPECT_TRUE(seen.count(p)) << p.first << " -> " << p.second;
}

TEST(MissionFsmTest, TeleopInAndOutOfEveryStateAndTheOperatorsButtons) {
  // Reach each state, take TELEOP, give it back: the same state, its work resumed.
  const std::vector<std::vector<Event>> to = {
      {},
      {ev(K::Start, 0)},
      {ev(K::Start, 0), ev(K::ScanDone, 1)},
      {ev(K::Start, 0), ev(K::ScanDone, 1), ev(K::NextSp, 2, "", {4, 0}, true), ev(K::NavActive, 3)},
      {ev(K::Start, 0), ev(K::ScanDone, 1), ev(K::NextSp, 2, "", {4, 0}, true), ev(K::NavActive, 3), ev(K::NavFailed, 4, "stuck")},
      {ev(K::Start, 0), ev(K::ScanDone, 1), ev(K::NextSp, 2, "", {4, 0}, true), ev(K::NavActive, 3), ev(K::NavFailed, 4, "stuck"),
       ev(K::BaseStopped, 5)},
      {ev(K::Start, 0), ev(K::ScanDone, 1), ev(K::NextSp, 2, "", {4, 0}, true), ev(K::NavActive, 3), ev(K::NavFailed, 4, "stuck"),
       ev(K::BaseStopped, 5), ev(K::NavActive, 6)},
      {},
      {ev(K::Start, 0), ev(K::ScanDone, 1), ev(K::PlannerDone, 2, "done")},
  };
  for (int s = 0; s < kMissionStates; ++s) {
    if (s == static_cast<int>(M::Teleop)) continue;
    MissionFsm f(cfg(), {0, 0});
    for (const auto& e : to[static_cast<std::size_t>(s)]) f.handle(e);
    ASSERT_EQ(static_cast<int>(f.state()), s);
    f.handle(ev(K::TeleopIn, 10));
    EXPECT_EQ(f.state(), M::Teleop);
    const auto a = f.handle(ev(K::TeleopOut, 11));
    EXPECT_EQ(static_cast<int>(f.state()), s) << toString(static_cast<M>(s));
    if (s == static_cast<int>(M::Moving)) EXPECT_TRUE(has(a, ActionKind::SendGoal));  // the goal is sent again
  }
  // X: drive to the start and pause; B resumes (no new scan at the start).
  MissionFsm f(cfg(), {0, 0});
  f.handle(ev(K::Start, 0));
  f.handle(ev(K::ScanDone, 1));
  f.handle(ev(K::NextSp, 2, "", {4, 0}, true));
  f.handle(ev(K::NavActive, 3));
  EXPECT_TRUE(has(f.handle(ev(K::ButtonX, 4)), ActionKind::SendGoal));
  EXPECT_EQ(f.state(), M::EndOfExperiment);
  f.handle(ev(K::NavReached, 9));
  EXPECT_EQ(f.state(), M::Idle);
  EXPECT_TRUE(f.snapshot().paused);
  EXPECT_TRUE(has(f.handle(ev(K::ButtonB, 10)), ActionKind::RequestNextSp));
  EXPECT_EQ(f.state(), M::ReadyToMove);
  EXPECT_EQ(f.snapshot().sps_done, 1);  // the experiment goes on
  // Y: stop; the current position is the target SP.
  f.handle(ev(K::NextSp, 11, "", {4, 0}, true));
  f.handle(ev(K::NavActive, 12));
  f.setRobot({2, 0.5});
  const auto y = f.handle(ev(K::ButtonY, 13));
  EXPECT_EQ(f.state(), M::Scanning);
  EXPECT_TRUE(has(y, ActionKind::CancelGoal));
  EXPECT_EQ(f.snapshot().target, Eigen::Vector2d(2, 0.5));
}

TEST(MissionFsmTest, RestoredFromItsSnapshotItContinues) {
  MissionFsm f(cfg(), {0, 0});
  f.handle(ev(K::Start, 0));
  f.handle(ev(K::ScanDone, 1));
  f.handle(ev(K::NextSp, 2, "", {4, 1}, true));
  f.handle(ev(K::NavActive, 3));
  ASSERT_EQ(f.state(), M::Moving);
  MissionFsm g(cfg(), f.snapshot());
  EXPECT_EQ(g.state(), M::Moving);
  const auto a = g.resumeActions();
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].kind, ActionKind::SendGoal);
  EXPECT_EQ(a[0].xy, Eigen::Vector2d(4, 1));
  g.handle(ev(K::NavReached, 9));
  EXPECT_EQ(g.state(), M::Scanning);
  g.handle(ev(K::ScanDone, 10));
  EXPECT_EQ(g.snapshot().sps_done, 2);  // the count went on from the journal's
}

TEST(GamepadTest, RtIsTheSafetyAndEachButtonMaps) {
  GamepadMapper m(GamepadConfig{});
  PadState p;
  auto press = [&](int b, bool v) { p.buttons[static_cast<std::size_t>(b)] = v; return m.update(p); };
  EXPECT_FALSE(press(xbox::kA, true).a);  // without RT nothing counts
  press(xbox::kA, false);
  p.axes[xbox::kRT] = 1;
  m.update(p);
  EXPECT_TRUE(press(xbox::kA, true).a);
  EXPECT_FALSE(m.update(p).a);  // an edge, once
  press(xbox::kA, false);
  EXPECT_TRUE(press(xbox::kB, true).b);
  EXPECT_TRUE(press(xbox::kX, true).x);
  EXPECT_TRUE(press(xbox::kY, true).y);
  EXPECT_TRUE(press(xbox::kStart, true).start);
  p.axes[xbox::kLT] = 1;
  auto i = m.update(p);
  EXPECT_TRUE(i.teleop_in && i.stop && i.teleop);
  p.axes[xbox::kLeftY] = -1;  // stick up
  i = press(xbox::kLB, true);
  EXPECT_TRUE(i.drive);
  EXPECT_DOUBLE_EQ(i.v_mps, GamepadConfig{}.max_v_mps);
  i = press(xbox::kLB, false);
  EXPECT_TRUE(i.stop && !i.drive);
  p.axes[xbox::kRT] = -1;  // the safety let go: teleop ends
  i = m.update(p);
  EXPECT_TRUE(i.teleop_out);
  // The device's bytes round-trip.
  std::vector<std::uint8_t> bytes;
  for (const auto& e : {JsEvent{100, -32767, kJsAxis, 5}, JsEvent{250, 1, kJsButton | kJsInit, 3}}) {
    const auto b = encodeJsEvent(e);
    bytes.insert(bytes.end(), b.begin(), b.end());
  }
  bytes.push_back(7);  // a partial record stays
  const auto ev2 = decodeJsEvents(bytes);
  ASSERT_EQ(ev2.size(), 2u);
  EXPECT_EQ(ev2[0].value, -32767);
  EXPECT_EQ(ev2[1].number, 3);
  EXPECT_EQ(bytes.size(), 1u);
}
