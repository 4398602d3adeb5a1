// Issue #15: the whole mission through the launcher (params/deploy/sim.ini) in the cell world,
// inside a private network namespace: the simulated Husky, the renderer, ess-slam, ess-nav,
// ess-planner, ess-controller and the Leica trigger fly a short mission to END OF EXPERIMENT,
// and the controller ends the deployment. Checked: the launcher's own exit, the scans (present
// once, checksum valid, the localization's pose), the journal, the log (states, no contact).
#include "ess/common/json.hpp"
#include "mission_netns.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <regex>
#include <set>

using namespace ess;
namespace fs = std::filesystem;

TEST(MissionNetnsTest, AShortMissionInTheCellWorldEndsInEndOfExperimentAndEndsTheDeployment) {
  ESS_IN_NETNS([](test::Report& r) {
    test::ShortMission m;
    const auto t0 = std::chrono::steady_clock::now();
    test::startShortMission(m);
    const int rc = test::waitTool(m.launcher, 450);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string run = m.run;
    r.check(rc == 0, "ess-launch exit status " + std::to_string(rc) + "\n" + test::slurp(run + "/logs/ess-launch.log"));
    r.check(took < 390, "the mission did not end the deployment (" + std::to_string(took) + " s)");
    test::checkFinishedMission(r, run, 2);
    if (r.failed()) return;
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
