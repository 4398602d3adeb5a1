// Issue #16 item 3: the short simulated mission of test_mission_netns under injected faults
// (ess-launch --fault): lost and delayed messages on every channel, a lost pose, failed scans,
// random kills. The mission must still end in END OF EXPERIMENT with every scan once, checksum
// valid, at the start or at its SP reached (test::checkFinishedMission), and RUN_DIR/faults.json
// must say what was injected: a fault that never happened proves nothing.
#include "ess/common/json.hpp"
#include "mission_netns.hpp"

#include <gtest/gtest.h>

#include <filesystem>

using namespace ess;
namespace fs = std::filesystem;

namespace {
struct FaultCase {
  std::string name, faults;
  std::string expect;  ///< the faults.json total that must be > 0 ("kills": the kills list)
};
std::string caseName(const testing::TestParamInfo<FaultCase>& i) { return i.param.name; }
void PrintTo(const FaultCase& c, std::ostream* os) { *os << c.faults; }
class MissionFaultsNetnsTest : public testing::TestWithParam<FaultCase> {};
}  // namespace

TEST_P(MissionFaultsNetnsTest, TheMissionEndsInEndOfExperimentWithEveryScanOnceAndReportsTheFaults) {
  const FaultCase c = GetParam();
  ESS_IN_NETNS([c](test::Report& r) {
    test::ShortMission m;
    test::startShortMission(m, 400, c.faults);
    const int rc = test::waitTool(m.launcher, 450);
    m.launcher = -1;
    const std::string launch_log = test::slurp(m.run + "/logs/ess-launch.log");
    r.check(rc == 0, "ess-launch exit status " + std::to_string(rc));
    // A scan of the controller's recovery when stuck (Fig. 3.8: at the safe checkpoint, or where
    // it stands) is counted, not a failure, under faults.
    const auto a = report::auditMissionRun(m.run, 2, 0.1, true);
    for (const auto& p : a.problems) r.check(false, p);
    r.check(fs::exists(m.run + "/faults.json"), "no faults.json");
    if (fs::exists(m.run + "/faults.json")) {
      const auto j = Json::parse(io::readFile(m.run + "/faults.json"));
      if (c.expect == "kills") {
        std::size_t kills = 0;
        for (const auto& k : j.at("kills")) kills += !k.at("process").is_null();
        r.check(kills >= 1, "no process was killed: " + j.at("kills").dump());
      } else {
        r.check(j.at("total").at(c.expect).get<std::uint64_t>() > 0, "nothing " + c.expect + ": " + j.at("total").dump());
      }
      // A killed planner goes on from planner.state (issue #16): each respawn says so, and the
      // planner's own count of the scans is the journal's (a planner starting over would count
      // only those after its last start).
      std::size_t planner_kills = 0;
      for (const auto& k : j.at("kills")) planner_kills += k.at("process").is_string() && k.at("process").get<std::string>() == "planner";
      if (planner_kills > 0) {
        const std::string plog = test::slurp(m.run + "/logs/planner.log");
        std::size_t resumed = 0;
        for (auto at = plog.find("resumed from"); at != std::string::npos; at = plog.find("resumed from", at + 1)) ++resumed;
        r.check(resumed >= 1, std::to_string(planner_kills) + " planner kills, " + std::to_string(resumed) + " resumed");
        const auto pj = Json::parse(io::readFile(m.run + "/planner/planner.json"));
        r.check(pj.at("scans").get<std::size_t>() == a.journal_scans,
                "planner.json counts " + pj.at("scans").dump() + " scans, the journal " + std::to_string(a.journal_scans));
      }
      r.check(c.name.find("planner") == std::string::npos || planner_kills > 0, "the planner was never killed");
      if (c.expect == "obstacles_placed") {
        // Both the husky (collisions) and the renderer (the LiDAR) placed it; the navigation saw it
        // on the LiDAR (the twin has no such box), and the robot never touched it (the audit).
        r.check(j.at("total").at("obstacles_placed").get<int>() == 2, "obstacles placed: " + j.at("events").dump());
        const std::string nav = test::slurp(m.run + "/logs/nav.log");
        r.check(nav.find("blocked") != std::string::npos, "the navigation never found the path blocked");
      }
      if (c.expect == "markers_moved") {
        // The localization's gate refused every moved marker: none used, some refused as jumps.
        const auto s = Json::parse(io::readFile(m.run + "/slam/summary.json")).at("slam");
        r.check(s.at("markers_used").get<int>() == 0 && s.at("rejections").at("markers_jump").get<int>() > 0,
                "markers used " + s.at("markers_used").dump() + ", refused as jumps " + s.at("rejections").at("markers_jump").dump());
      }
      if (c.expect == "dropped") {  // about the fraction asked, over every channel that is not exempt
        std::uint64_t received = 0, dropped = 0;
        for (const auto& p : j.at("processes"))
          for (const auto& [ch, n] : p.at("channels").items())
            if (ch != "SIM_CLOCK" && ch != "SIM_ACK") {
              received += n.at("received").get<std::uint64_t>();
              dropped += n.at("dropped").get<std::uint64_t>();
            }
        const double f = received ? static_cast<double>(dropped) / static_cast<double>(received) : 0;
        r.check(received > 1000 && f > 0.08 && f < 0.12, "dropped " + std::to_string(dropped) + " of " + std::to_string(received));
      }
    }
    if (r.failed()) r.check(false, "ess-launch.log:\n" + launch_log);
    if (const char* keep = std::getenv("ESS_TEST_KEEP_RUNS")) {
      std::error_code ec;
      fs::copy(m.run, fs::path(keep) / c.name, fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
    }
  });
}

INSTANTIATE_TEST_SUITE_P(
    Faults, MissionFaultsNetnsTest,
    testing::Values(FaultCase{"drop_10_percent", "drop=0.1,seed=3", "dropped"},
                    FaultCase{"delay_20_percent", "delay=0.2,delay_ms=300,seed=4", "delayed"},
                    FaultCase{"pose_lost_for_8_s", "blackout=LOCALIZATION_POSE:12:8", "blacked_out"},
                    FaultCase{"scans_fail", "scan_fail=0.5,seed=5", "scans_failed"},
                    FaultCase{"random_kills", "kill_period_s=15,seed=6", "kills"},
                    // Four or five kills of ess-slam, some while driving: before the state's map
                    // file these two seeds put scans 0.14-0.44 m off.
                    FaultCase{"slam_killed_while_driving_seed_1", "kill_period_s=12,kill_processes=slam,seed=1", "kills"},
                    FaultCase{"slam_killed_while_driving_seed_4", "kill_period_s=12,kill_processes=slam,seed=4", "kills"},
                    // The planner killed again and again: it goes on from its planner.state.
                    FaultCase{"planner_killed", "kill_period_s=20,kill_processes=planner,seed=2", "kills"},
                    // A 1 m box appears at 5 s on the second SP (4.27, -0.05), in the hall, not in the twin.
                    FaultCase{"blocked_path", "block=4.27:-0.05:1.0:5", "obstacles_placed"},
                    // Every marker of the cell drawn 0.5 m east of where the localization's map has it.
                    FaultCase{"moved_markers", "move_marker=0:0.5:0 1:0.5:0 2:0.5:0 3:0.5:0 4:0.5:0 5:0.5:0 6:0.5:0 7:0.5:0 8:0.5:0 9:0.5:0",
                              "markers_moved"}),
    caseName);
