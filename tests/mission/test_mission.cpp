// MissionCore driven step by step on the cell world (Sec. 4.2 setting): a fake robot that reaches
// every goal exactly gives the SPs, scans and scores of ess-offline's runOffline; a robot that
// fails some goals gets them skipped, with the reason, and the mission still ends.
#include "ess/io/world_io.hpp"
#include "ess/mission/mission_core.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/offline_robot.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <memory>
#include <ostream>

namespace ess::mission {
// Test names and messages show the strategy's name.
void PrintTo(Strategy s, std::ostream* os) { *os << toString(s); }
}  // namespace ess::mission

using ess::mission::Action;
using ess::mission::MissionCore;
using ess::pipeline::OfflineParams;
using ess::pipeline::OfflineRobot;
using ess::test::TempDir;

namespace {

const std::string kCell = std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell";

// params/ess.ini, coarse: cheap scanners (Ang comb 2, terrestrial 1 deg), a few scans.
OfflineParams quickParams(ess::mission::Strategy strategy, int total_scans, int pk_sps) {
  OfflineParams p = ess::pipeline::readOfflineParams(std::string(ESS_SOURCE_DIR) + "/params/ess.ini");
  ess::sim::applyAngComb(p.sensors, 2);
  p.sensors.terrestrial.h_res_deg = p.sensors.terrestrial.v_res_deg = 1.0;
  p.save_scans = false;
  p.mission.strategy = strategy;
  p.mission.total_scans = total_scans;
  p.mission.pk_sps = pk_sps;
  return p;
}

// The cell world with the "nine" disturbance: the truth the scanners see.
std::string disturbedCell(const TempDir& t) {
  ess::world::DisturbConfig dc;
  dc.preset = ess::world::DisturbPreset::Nine;
  ess::pipeline::disturbWorld(ess::io::loadWorld(kCell), dc, t / "truth", true);
  return t / "truth";
}

// A mission driven by hand. `fail(n, action)` decides whether the n-th goal (1-based) fails.
struct SteppedMission {
  std::vector<ess::pipeline::ScanRecord> scans;
  std::vector<Action> actions;
  std::vector<Eigen::Vector2d> failed_goals;
};
SteppedMission stepMission(MissionCore& core, OfflineRobot& robot, const std::function<bool(int)>& fail = {}) {
  SteppedMission m;
  int goals = 0;
  for (int step = 0; step < 1000; ++step) {
    const Action a = core.next();
    m.actions.push_back(a);
    if (a.kind == Action::Kind::Done) return m;
    if (a.kind == Action::Kind::ScanHere) {
      m.scans.push_back(robot.scan(a, core).record);
      continue;
    }
    if (fail && fail(++goals)) {
      // Stuck halfway along the planned path.
      const Eigen::Vector2d stuck = a.path.xy[a.path.xy.size() / 2];
      core.onGoalFailed("blocked by a pallet", stuck);
      EXPECT_EQ(core.position(), stuck);
      m.failed_goals.push_back(a.xy);
      continue;
    }
    robot.drive(a, core);
  }
  ADD_FAILURE() << "the mission did not end";
  return m;
}

class SteppedMatchesOffline : public ::testing::TestWithParam<ess::mission::Strategy> {};

}  // namespace

TEST_P(SteppedMatchesOffline, SameSpsScansAndScores) {
  TempDir t;
  const std::string truth = disturbedCell(t);
  const OfflineParams P = quickParams(GetParam(), 5, 3);
  const auto offline = ess::pipeline::runOffline(kCell, truth, P, t / "run");

  const auto w = ess::pipeline::loadOfflineWorlds(kCell, truth, P.resolution_m);
  const auto comb = ess::pipeline::offlineScanners(P);
  MissionCore core(w.prior, w.start_xy, ess::pipeline::missionConfigOf(P, comb));
  OfflineRobot robot(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m);
  const auto stepped = stepMission(core, robot);

  ASSERT_EQ(stepped.scans.size(), offline.scans.size());
  ASSERT_EQ(stepped.scans.size(), 5u);
  for (std::size_t k = 0; k < stepped.scans.size(); ++k) {
    const auto &a = stepped.scans[k], &b = offline.scans[k];
    SCOPED_TRACE("scan " + std::to_string(k + 1));
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.phase, b.phase);
    EXPECT_EQ(a.xy, b.xy);
    EXPECT_EQ(a.path_m, b.path_m);
    EXPECT_EQ(a.gain, b.gain);
    EXPECT_EQ(a.part, b.part);
    EXPECT_EQ(a.lidar_points, b.lidar_points);
    EXPECT_EQ(a.terrestrial_points, b.terrestrial_points);
    EXPECT_EQ(a.S_terrestrial, b.S_terrestrial);
    EXPECT_EQ(a.SM_terrestrial, b.SM_terrestrial);
    EXPECT_EQ(a.S_lidar, b.S_lidar);
    EXPECT_EQ(a.SM_lidar, b.SM_lidar);
  }
  EXPECT_EQ(core.pathLength(), offline.path_length_m);
  EXPECT_EQ(core.stopReason(), offline.stop_reason);
  EXPECT_EQ(core.stopReason(), "scan budget reached");
  EXPECT_TRUE(core.skipped().empty());
  // The mission ends at the start, then keeps answering Done.
  EXPECT_EQ(stepped.actions[stepped.actions.size() - 2].kind, Action::Kind::ReturnToStart);
  EXPECT_EQ(core.position(), w.start_xy);
  EXPECT_EQ(core.next().kind, Action::Kind::Done);
  const char* first = GetParam() == ess::mission::Strategy::EssWithPk ? "pk" : "start";
  EXPECT_EQ(stepped.scans.front().phase, first);
}

INSTANTIATE_TEST_SUITE_P(Strategies, SteppedMatchesOffline,
                         ::testing::Values(ess::mission::Strategy::EssWithPk, ess::mission::Strategy::EssWithoutPk,
                                           ess::mission::Strategy::Frontier),
                         [](const auto& info) { return std::string(ess::mission::toString(info.param)); });

TEST(MissionCoreGoals, FailedGoalsAreSkippedAndTheMissionEnds) {
  TempDir t;
  const std::string truth = disturbedCell(t);
  const OfflineParams P = quickParams(ess::mission::Strategy::EssWithPk, 5, 3);
  const auto w = ess::pipeline::loadOfflineWorlds(kCell, truth, P.resolution_m);
  const auto comb = ess::pipeline::offlineScanners(P);
  MissionCore core(w.prior, w.start_xy, ess::pipeline::missionConfigOf(P, comb));
  OfflineRobot robot(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m);
  // The 2nd goal (a PK SP) and the 4th (after the PK phase: an NBS SP) fail.
  const auto m = stepMission(core, robot, [](int goal) { return goal == 2 || goal == 4; });

  ASSERT_EQ(m.failed_goals.size(), 2u);
  ASSERT_EQ(core.skipped().size(), 2u);
  EXPECT_EQ(core.skipped()[0].sp.phase, ess::mission::SpPhase::Pk);
  EXPECT_EQ(core.skipped()[0].sp.xy, core.pkPlan()[1].xy);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(core.skipped()[k].reason, "blocked by a pallet");
    EXPECT_EQ(core.skipped()[k].sp.xy, m.failed_goals[k]);
    EXPECT_EQ(core.skipped()[k].sp.index, 0);
  }
  // No scan at a failed goal; the scans are numbered 1..n in order; the budget is still spent.
  for (const auto& s : core.scans())
    for (const auto& g : m.failed_goals) EXPECT_GT((s.xy - g).norm(), 1e-6) << s.index;
  ASSERT_EQ(core.scans().size(), 5u);
  for (std::size_t k = 0; k < core.scans().size(); ++k) EXPECT_EQ(core.scans()[k].index, static_cast<int>(k) + 1);
  EXPECT_EQ(m.actions.back().kind, Action::Kind::Done);
  EXPECT_EQ(m.actions.back().reason, "scan budget reached");
  EXPECT_TRUE(core.done());
  EXPECT_EQ(core.position(), w.start_xy);
}

// Scans not saved (a sweep): the robot skips the scan files' grids, and its terrestrial returns,
// hence its terrestrial model and every score, are the ones of a robot that builds the files.
// The terrestrial scanner here has every effect of [scanner.terrestrial] (pointing error, losses,
// mixed pixels) and a 0.5-deg grid, so that the snapping is exercised on many returns.
TEST(OfflineRobotFiles, NoFilesSameReturnsModelsAndScores) {
  TempDir t;
  const std::string truth = disturbedCell(t);
  OfflineParams P = quickParams(ess::mission::Strategy::EssWithPk, 3, 2);
  P.sensors.terrestrial.h_res_deg = P.sensors.terrestrial.v_res_deg = 0.5;
  const auto w = ess::pipeline::loadOfflineWorlds(kCell, truth, P.resolution_m);
  const auto comb = ess::pipeline::offlineScanners(P);
  ASSERT_GT(comb.terrestrial.effects.mixed_pixel_probability, 0.0);
  ASSERT_GT(comb.terrestrial.effects.angular_sigma_deg, 0.0);
  MissionCore core_a(w.prior, w.start_xy, ess::pipeline::missionConfigOf(P, comb));
  MissionCore core_b(w.prior, w.start_xy, ess::pipeline::missionConfigOf(P, comb));
  OfflineRobot with_files(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m);
  OfflineRobot without(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m);
  without.keepFiles(false);
  std::size_t scans = 0;
  for (int step = 0; step < 200; ++step) {
    const Action a = core_a.next(), b = core_b.next();
    ASSERT_EQ(a.kind, b.kind);
    if (a.kind == Action::Kind::Done) break;
    if (a.kind != Action::Kind::ScanHere) {
      with_files.drive(a, core_a);
      without.drive(b, core_b);
      continue;
    }
    const auto sa = with_files.scan(a, core_a), sb = without.scan(b, core_b);
    SCOPED_TRACE("scan " + std::to_string(++scans));
    EXPECT_FALSE(sa.file.points.empty());
    EXPECT_TRUE(sb.file.points.empty());
    EXPECT_GT(sa.record.terrestrial_points, 1000u);
    EXPECT_EQ(sa.record.terrestrial_points, sb.record.terrestrial_points);
    EXPECT_EQ(sa.record.xy, sb.record.xy);
    EXPECT_EQ(sa.record.S_terrestrial, sb.record.S_terrestrial);
    EXPECT_EQ(sa.record.SM_terrestrial, sb.record.SM_terrestrial);
    EXPECT_EQ(sa.record.SM_lidar, sb.record.SM_lidar);
    // The whole terrestrial model, byte for byte.
    EXPECT_TRUE(with_files.terrestrialModel().data() == without.terrestrialModel().data());
  }
  EXPECT_EQ(scans, 3u);
}

// Issue #16 (the planner's state on disk): a mission whose core is saved and restored into a new
// core over and over (every few steps: with a goal outstanding, a scan outstanding, nothing
// outstanding, in the PK and the NBS phase, after a failed goal) flies exactly the mission of a
// core never interrupted: the same actions, scans, skipped SPs, path and models.
TEST(MissionCoreState, ACoreRestoredMidMissionFliesTheSameMission) {
  TempDir t;
  const std::string truth = disturbedCell(t);
  const OfflineParams P = quickParams(ess::mission::Strategy::EssWithPk, 6, 3);
  const auto w = ess::pipeline::loadOfflineWorlds(kCell, truth, P.resolution_m);
  const auto comb = ess::pipeline::offlineScanners(P);
  const auto cfg = ess::pipeline::missionConfigOf(P, comb);
  const auto fail = [](int goal) { return goal == 4; };

  MissionCore whole(w.prior, w.start_xy, cfg);
  OfflineRobot robot_a(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m);
  const auto a = stepMission(whole, robot_a, fail);

  auto core = std::make_unique<MissionCore>(w.prior, w.start_xy, cfg);
  OfflineRobot robot_b(w.truth_mesh, w.truth, comb, P.mission.seed, P.lidar_spacing_m);
  std::vector<Action> actions;
  int goals = 0, restores = 0;
  std::size_t max_bytes = 0;
  // A respawn: a new core from the prior, then the state saved by the old one.
  const auto respawn = [&] {
    const std::string bytes = core->saveState();
    max_bytes = std::max(max_bytes, bytes.size());
    core = std::make_unique<MissionCore>(w.prior, w.start_xy, cfg);
    core->restoreState(bytes);
    ++restores;
  };
  for (int step = 0; step < 1000; ++step) {
    if (step % 2 == 1) respawn();
    const Action act = core->next();
    actions.push_back(act);
    if (act.kind == Action::Kind::Done) break;
    if (act.kind == Action::Kind::ScanHere) {
      if (step % 4 == 0) respawn();  // the scan outstanding when it is saved
      robot_b.scan(act, *core);
      continue;
    }
    if (fail(++goals)) {
      const Eigen::Vector2d stuck = act.path.xy[act.path.xy.size() / 2];
      respawn();  // the goal outstanding
      core->onGoalFailed("blocked by a pallet", stuck);
      continue;
    }
    robot_b.drive(act, *core);
  }
  EXPECT_GT(restores, 8);
  ASSERT_EQ(actions.size(), a.actions.size());
  for (std::size_t k = 0; k < actions.size(); ++k) {
    SCOPED_TRACE("action " + std::to_string(k));
    EXPECT_EQ(actions[k].kind, a.actions[k].kind);
    EXPECT_EQ(actions[k].xy, a.actions[k].xy);
    EXPECT_EQ(actions[k].gain, a.actions[k].gain);
    EXPECT_EQ(actions[k].reason, a.actions[k].reason);
  }
  ASSERT_EQ(core->scans().size(), whole.scans().size());
  for (std::size_t k = 0; k < whole.scans().size(); ++k) EXPECT_EQ(core->scans()[k].xy, whole.scans()[k].xy);
  ASSERT_EQ(core->skipped().size(), 1u);
  EXPECT_EQ(core->skipped()[0].reason, whole.skipped()[0].reason);
  EXPECT_EQ(core->pathLength(), whole.pathLength());
  EXPECT_EQ(core->stopReason(), whole.stopReason());
  EXPECT_EQ(core->dynamicModel().data(), whole.dynamicModel().data());
  EXPECT_EQ(core->staticModel().data(), whole.staticModel().data());
  EXPECT_TRUE(core->done());
  // A core that only replans from the prior (no state) starts over with the first PK SP.
  MissionCore fresh(w.prior, w.start_xy, cfg);
  EXPECT_EQ(fresh.next().xy, a.actions.front().xy);
  std::printf("[ mission state ] %d restores, the largest state %zu bytes (grid %zu voxels)\n", restores, max_bytes,
              whole.dynamicModel().data().size());
}
