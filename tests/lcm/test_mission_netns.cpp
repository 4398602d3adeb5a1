// Issue #15: the whole mission through the launcher (params/deploy/sim.ini) in the cell world,
// inside a private network namespace: the simulated Husky, the renderer, ess-slam, ess-nav,
// ess-planner, ess-controller and the Leica trigger fly a short mission to END OF EXPERIMENT,
// and the controller ends the deployment. Checked: the launcher's own exit, the scans (present
// once, checksum valid, the localization's pose), the journal, the log (states, no contact).
#include "ess/bridge/convert.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/mission_report/mission_report.hpp"
#include "netns.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <regex>
#include <set>

using namespace ess;
namespace fs = std::filesystem;

namespace {
const std::string kSrc = ESS_SOURCE_DIR;
const std::string kBin = ESS_BIN_DIR;
}  // namespace

TEST(MissionNetnsTest, AShortMissionInTheCellWorldEndsInEndOfExperimentAndEndsTheDeployment) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    // Light sensors and short scans; 3 SPs (2 of the PK phase).
    const std::string nodes = test::paramsOverriding(
        kSrc + "/params/deploy/mission.ini", dir.str(), "mission.ini",
        {{"controller", "max_sps", "3"},
         {"leica", "duration_s", "2"},
         {"renderer", "camera_period_ms", "1000"},
         {"scanner.lidar", "pattern", "grid"},
         {"scanner.lidar", "h_res_deg", "1.0"},
         {"scanner.lidar", "v_res_deg", "2.0"},
         {"scanner.terrestrial", "h_res_deg", "1.0"},
         {"scanner.terrestrial", "v_res_deg", "1.0"}});
    const std::string ess_ini = test::paramsOverriding(kSrc + "/params/ess.ini", dir.str(), "ess.ini",
                                                       {{"pk", "max_sps", "2"}, {"offline", "pk_sps", "2"}, {"offline", "total_scans", "3"}});
    std::string d = test::slurp(kSrc + "/params/deploy/sim.ini");
    d = std::regex_replace(d, std::regex("\\[deploy\\]\n"), "[deploy]\nroot = " + kSrc + "\n");
    test::writeText(dir / "sim.ini", d);
    const std::string run = dir / "run";
    const std::string cell = kSrc + "/datasets/worlds/cell";
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t l = test::startTool("ess-launch", {dir / "sim.ini", "--run-dir", run, "--for-s", "400", "--set",
                                                   "bin=" + kBin + ",params=" + nodes + ",ess_params=" + ess_ini + ",world=" + cell +
                                                       ",prior=" + cell + ",markers=" + kSrc + "/params/markers/cell.ini"},
                                    dir / "launch.out");
    const int rc = test::waitTool(l, 450);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string launch_log = test::slurp(run + "/logs/ess-launch.log");
    r.check(rc == 0, "ess-launch exit status " + std::to_string(rc) + "\n" + launch_log);
    r.check(took < 390, "the mission did not end the deployment (" + std::to_string(took) + " s)\n" + launch_log);
    r.check(launch_log.find("controller: exited with status 0: it ends the deployment") != std::string::npos,
            "the controller did not end the deployment:\n" + launch_log);
    if (r.failed()) return;
    // The log: the states up to END OF EXPERIMENT, no contact, the scans.
    const auto L = report::readMissionLog({run + "/lcm.log"});
    r.check(L.reached_end, "no END_OF_EXPERIMENT in the log; last state " + L.final_state);
    r.check(L.contacts == 0, std::to_string(L.contacts) + " contacts with the hall");
    r.check(L.scans.size() >= 2, std::to_string(L.scans.size()) + " scans");
    std::set<std::string> paths;
    for (const auto& s : L.scans) {
      r.check(paths.insert(s.path).second, "scan announced twice: " + s.path);
      if (!fs::exists(s.path)) {
        r.check(false, "missing scan " + s.path);
        continue;
      }
      const auto scan = io::readScan(s.path);
      r.check(bridge::scanChecksum(scan) == scan.meta.at("checksum"), "bad checksum: " + s.path);
      r.check(scan.pose_kind == io::PoseKind::Estimated, "the scan's pose is not the localization's: " + s.path);
      const auto truth = io::readScanTruth(io::truthPathOf(s.path));
      const double off = (scan.pose.translation() - truth.pose.translation()).norm();
      r.check(off < 0.1, s.path + ": the localization's pose is " + std::to_string(off) + " m from the truth");
    }
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(run + "/scans")) files += e.path().extension() == ".pcd";
    r.check(files == L.scans.size(), std::to_string(files) + " scan files for " + std::to_string(L.scans.size()) + " SCAN_DONE");
    // The journal: the controller's last state and the SPs done.
    const std::string journal = run + "/controller/controller.journal.json";
    r.check(fs::exists(journal), "no controller journal");
    if (fs::exists(journal)) {
      const auto j = Json::parse(io::readFile(journal));
      r.check(j.dump().find("END") != std::string::npos || j.dump().find("IDLE") != std::string::npos, "journal: " + j.dump());
    }
    r.check(fs::exists(run + "/planner/sps.csv"), "no planner/sps.csv");
    r.check(fs::exists(run + "/controller/mission_timeline.png"), "no mission_timeline.png");
  });
}
