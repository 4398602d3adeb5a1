// The action/observation protocol of MissionCore, on a small empty hall without any scan data
// (no LiDAR: nothing is traversable, so the NBS phase ends at once).
#include "ess/mission/mission_core.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

using ess::mission::Action;
using ess::mission::MissionConfig;
using ess::mission::MissionCore;
using ess::mission::MissionPhase;
using ess::mission::Strategy;

namespace {

// A 4 m x 4 m x 2 m prior, free (no objects), 0.2 m voxels.
ess::raycast::StateGrid emptyPrior() {
  ess::world::GridGeometry g;
  g.origin = {-2, -2, 0};
  g.resolution = 0.2;
  g.size = {20, 20, 10};
  return ess::raycast::StateGrid(g, ess::raycast::VoxelState::Free);
}

MissionConfig config(Strategy s, int total_scans) {
  MissionConfig c;
  c.strategy = s;
  c.total_scans = total_scans;
  c.terrestrial = ess::raycast::ScannerModel::terrestrial(2.0, 1.0);
  return c;
}

// The start scan of ess_nopk / frontier: ScanHere where the robot stands, then its record.
void scanAtStart(MissionCore& core) {
  const Action a = core.next();
  ASSERT_EQ(a.kind, Action::Kind::ScanHere);
  EXPECT_EQ(a.xy, core.start());
  EXPECT_EQ(a.phase, ess::mission::SpPhase::Start);
  core.onTerrestrialScanDone();
}

}  // namespace

TEST(MissionProtocol, ObservationsWithoutTheirActionAreErrors) {
  const auto prior = emptyPrior();
  MissionCore core(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 3));
  EXPECT_EQ(core.phase(), MissionPhase::Start);
  EXPECT_THROW(core.onGoalReached({0, 0}), std::logic_error);  // no goal yet
  EXPECT_THROW(core.onGoalFailed("x", {0, 0}), std::logic_error);
  EXPECT_THROW(core.onTerrestrialScanDone(), std::logic_error);
  const Action a = core.next();
  ASSERT_EQ(a.kind, Action::Kind::ScanHere);
  EXPECT_THROW(core.next(), std::logic_error);                 // the scan is outstanding
  EXPECT_THROW(core.onGoalReached({0, 0}), std::logic_error);  // a scan, not a goal
  core.onTerrestrialScanDone();
  ASSERT_EQ(core.scans().size(), 1u);
  EXPECT_EQ(core.scans()[0].index, 1);
  EXPECT_EQ(core.scans()[0].xy, Eigen::Vector2d(0.5, 0.5));
  EXPECT_THROW(core.onTerrestrialScanDone(), std::logic_error);  // answered already
}

TEST(MissionProtocol, DoneAfterTheScanBudget) {
  const auto prior = emptyPrior();
  MissionCore core(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 1));
  scanAtStart(core);
  const Action back = core.next();
  ASSERT_EQ(back.kind, Action::Kind::ReturnToStart);
  EXPECT_EQ(back.xy, core.start());
  EXPECT_NE(back.reason.find("scan budget reached"), std::string::npos) << back.reason;
  EXPECT_EQ(core.phase(), MissionPhase::FinalReturn);
  core.onGoalReached(core.start());
  for (int k = 0; k < 2; ++k) {  // and stays done
    const Action done = core.next();
    EXPECT_EQ(done.kind, Action::Kind::Done);
    EXPECT_EQ(done.reason, "scan budget reached");
  }
  EXPECT_TRUE(core.done());
  EXPECT_EQ(core.stopReason(), "scan budget reached");
  EXPECT_EQ(core.missionTime(), 180.0);  // one scan, no path
}

TEST(MissionProtocol, NothingToExploreEndsTheMissionCleanly) {
  // Nothing known: no NBS candidate reaches min_gain and no frontier is reachable; the robot is at
  // the start, so there is no early return either: back to the start (a null leg) and done.
  const auto prior = emptyPrior();
  const std::pair<Strategy, const char*> cases[] = {{Strategy::EssWithoutPk, "best gain below min_gain"},
                                                    {Strategy::Frontier, "no frontier and no unscanned place left"}};
  for (const auto& [strategy, reason] : cases) {
    MissionCore core(prior, {0.5, 0.5}, config(strategy, 5));
    scanAtStart(core);
    ASSERT_EQ(core.next().kind, Action::Kind::ReturnToStart);
    core.onGoalReached(core.start());
    EXPECT_EQ(core.next().kind, Action::Kind::Done);
    EXPECT_EQ(core.stopReason(), reason);
    EXPECT_FALSE(core.returnedToStartEarly());
  }
}

TEST(MissionProtocol, AFailedReturnIsNoTeleport) {
  const auto prior = emptyPrior();
  MissionCore core(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 1));
  scanAtStart(core);
  ASSERT_EQ(core.next().kind, Action::Kind::ReturnToStart);
  core.onGoalFailed("e-stop", {1.0, 0.5});
  EXPECT_EQ(core.position(), Eigen::Vector2d(1.0, 0.5));  // where the robot reported itself
  EXPECT_DOUBLE_EQ(core.pathLength(), 0.5);
  const Action done = core.next();
  EXPECT_EQ(done.kind, Action::Kind::Done);
  EXPECT_EQ(done.reason, "scan budget reached (return to the start failed: e-stop)");
  EXPECT_TRUE(core.skipped().empty());  // a return has no SP to skip
}

TEST(MissionProtocol, TheStopwatchTimesDecisions) {
  const auto prior = emptyPrior();
  double t = 0;
  MissionCore core(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 5), [&t] { return t += 0.25; });
  scanAtStart(core);
  core.next();
  ASSERT_EQ(core.decisionTimes().size(), 1u);
  EXPECT_DOUBLE_EQ(core.decisionTimes()[0], 0.25);
}

TEST(MissionProtocol, InvalidConfigsAndNames) {
  const auto prior = emptyPrior();
  EXPECT_THROW(MissionCore(prior, {0, 0}, config(Strategy::EssWithoutPk, 0)), std::invalid_argument);
  MissionConfig c = config(Strategy::EssWithoutPk, 3);
  c.robot_speed_mps = 0;
  EXPECT_THROW(MissionCore(prior, {0, 0}, c), std::invalid_argument);
  EXPECT_EQ(ess::mission::parseStrategy("frontier"), Strategy::Frontier);
  EXPECT_THROW(ess::mission::parseStrategy("greedy"), std::invalid_argument);
  EXPECT_STREQ(ess::mission::toString(Strategy::EssWithPk), "ess_pk");
  EXPECT_STREQ(ess::mission::toString(ess::mission::SpPhase::Revisit), "revisit");
  EXPECT_STREQ(ess::mission::toString(Action::Kind::ReturnToStart), "return_to_start");
}

// Issue #16: a saved state that is cut short, damaged or another mission's is refused with the
// reason, and the core that refused it is unchanged.
TEST(MissionProtocol, ABadStateIsRefusedAndTheCoreUnchanged) {
  const auto prior = emptyPrior();
  MissionCore a(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 3));
  scanAtStart(a);
  const std::string good = a.saveState();
  MissionCore b(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 3));
  const auto expectRefused = [&](const std::string& bytes, const std::string& why) {
    try {
      b.restoreState(bytes);
      ADD_FAILURE() << "accepted; expected: " << why;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
    EXPECT_TRUE(b.scans().empty());
    EXPECT_EQ(b.phase(), MissionPhase::Start);
  };
  expectRefused("", "not an ess-mission-state");
  expectRefused("hello", "not an ess-mission-state");
  expectRefused(good.substr(0, good.size() / 2), "checksum");
  std::string flipped = good;
  flipped[flipped.size() / 3] ^= 0x20;
  expectRefused(flipped, "checksum");
  MissionCore other(prior, {-0.5, 0.5}, config(Strategy::EssWithoutPk, 3));
  expectRefused(other.saveState(), "the start differs");
  MissionCore budget(prior, {0.5, 0.5}, config(Strategy::EssWithoutPk, 4));
  expectRefused(budget.saveState(), "total_scans differs");
  // The good one restores: the scan, its phase, and the next answers of the original.
  b.restoreState(good);
  ASSERT_EQ(b.scans().size(), 1u);
  EXPECT_EQ(b.phase(), a.phase());
  const Action na = a.next(), nb = b.next();
  EXPECT_EQ(na.kind, nb.kind);
  EXPECT_EQ(na.reason, nb.reason);
  EXPECT_EQ(b.saveState(), a.saveState());
}
