// Issue #16 item 2: the short simulated mission of test_mission_netns with one of its processes
// killed (SIGKILL: no chance to clean up) once, at a point of the mission; ess-launch respawns it
// and the mission must still end in END OF EXPERIMENT, with every scan announced once, present
// once and its checksum valid (test::checkFinishedMission). And the launcher killed with
// everything (a power loss), then `ess-launch --resume` in the same run directory.
#include "ess/common/json.hpp"
#include "mission_netns.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

using namespace ess;
namespace fs = std::filesystem;

namespace {

// The pid of `process` in the launcher's status.ini, -1 when not (yet) running.
pid_t pidOf(const std::string& run, const std::string& process) {
  std::ifstream in(run + "/status.ini");
  std::string line, section;
  while (std::getline(in, line)) {
    if (line.size() > 2 && line[0] == '[') section = line.substr(1, line.find(']') - 1);
    else if (section == process && line.rfind("pid = ", 0) == 0) return static_cast<pid_t>(std::stol(line.substr(6)));
  }
  return -1;
}

std::size_t scanFiles(const std::string& run) {
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(run + "/scans", ec)) n += e.path().extension() == ".pcd";
  return n;
}

struct KillCase {
  std::string process;
  std::size_t after_scans;  ///< killed once this many scan files exist
};
std::string caseName(const testing::TestParamInfo<KillCase>& i) {
  return i.param.process + "_after_" + std::to_string(i.param.after_scans) + "_scans";
}

class MissionKillNetnsTest : public testing::TestWithParam<KillCase> {};

}  // namespace

TEST_P(MissionKillNetnsTest, TheMissionEndsInEndOfExperimentWithEveryScanOnce) {
  const KillCase c = GetParam();
  ESS_IN_NETNS([c](test::Report& r) {
    test::ShortMission m;
    test::startShortMission(m);
    const auto t0 = std::chrono::steady_clock::now();
    pid_t killed = -1;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(300)) {
      int status = 0;
      if (waitpid(m.launcher, &status, WNOHANG) == m.launcher) {
        m.launcher = -1;
        break;
      }
      if (killed < 0 && scanFiles(m.run) >= c.after_scans) {
        const pid_t p = pidOf(m.run, c.process);
        if (p > 0 && kill(p, SIGKILL) == 0) killed = p;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (m.launcher > 0) {
      r.check(test::waitTool(m.launcher, 150) == 0, "ess-launch did not end in time");
      m.launcher = -1;
    }
    const std::string launch_log = test::slurp(m.run + "/logs/ess-launch.log");
    r.check(killed > 0, c.process + " was never killed (the mission ended first?)\n" + launch_log);
    r.check(launch_log.find(c.process + ": killed by Killed") != std::string::npos &&
                launch_log.find(c.process + ": restarted 1 times during the run") != std::string::npos,
            "the launcher did not log the kill and the one restart of " + c.process);
    test::checkFinishedMission(r, m.run, 2);
    if (r.failed()) r.check(false, "ess-launch.log:\n" + launch_log);
    if (const char* keep = std::getenv("ESS_TEST_KEEP_RUNS")) {  // for a look at the logs afterwards
      std::error_code ec;
      fs::copy(m.run, fs::path(keep) / c.process, fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
    }
  });
}

INSTANTIATE_TEST_SUITE_P(EachProcessOnce, MissionKillNetnsTest,
                         testing::Values(KillCase{"husky", 1}, KillCase{"leica", 1}, KillCase{"renderer", 1},
                                         KillCase{"slam", 1}, KillCase{"nav", 1}, KillCase{"planner", 1},
                                         KillCase{"controller", 1}, KillCase{"husky", 2}, KillCase{"leica", 2},
                                         KillCase{"renderer", 2}, KillCase{"slam", 2}, KillCase{"nav", 2},
                                         KillCase{"planner", 2}, KillCase{"controller", 2}),
                         caseName);

TEST(MissionResumeNetnsTest, TheLauncherKilledWithEverythingThenResumeFinishesTheMissionWithNoScanLostOrTwice) {
  ESS_IN_NETNS([](test::Report& r) {
    test::ShortMission m;
    test::startShortMission(m);
    const std::string journal = m.run + "/controller/controller.journal.json";
    // Killed once two SPs are scanned and the robot drives to the third (no scan under way).
    const auto t0 = std::chrono::steady_clock::now();
    bool killed = false;
    while (!killed && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(200)) {
      try {
        const auto j = Json::parse(io::readFile(journal));
        if (j.at("sps_done").get<int>() >= 2 && j.at("state").get<std::string>() == "MOVING") {
          // lcm-logger flushes every 100 ms: what it got in the last 100 ms before a power loss is
          // not in the recording (the mission does not need it: its state is the journal, the
          // scans and the state files). 300 ms later the 2nd SCAN_DONE is on disk to be counted.
          std::this_thread::sleep_for(std::chrono::milliseconds(300));
          killed = kill(m.launcher, SIGKILL) == 0;
        }
      } catch (const std::exception&) {
      }
      if (!killed) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    r.check(killed, "the mission never reached MOVING after 2 scans");
    if (!killed) return;
    test::waitTool(m.launcher, 30);
    // Its children die with it (PR_SET_PDEATHSIG): wait until none of status.ini's pids lives.
    for (const char* p : {"husky", "leica", "renderer", "slam", "nav", "planner", "controller"}) {
      const pid_t pid = pidOf(m.run, p);
      for (int i = 0; pid > 0 && kill(pid, 0) == 0 && i < 500; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      r.check(pid <= 0 || kill(pid, 0) != 0, std::string(p) + " outlived the launcher");
    }
    const std::size_t scans_before = scanFiles(m.run);
    test::startShortMission(m, 400, "", true);
    r.check(test::waitTool(m.launcher, 450) == 0, "ess-launch --resume did not end cleanly");
    m.launcher = -1;
    const std::string launch_log = test::slurp(m.run + "/logs/ess-launch.log");
    r.check(launch_log.find("(resumed)") != std::string::npos, "the second launch was not a resume:\n" + launch_log);
    r.check(test::slurp(m.run + "/logs/husky.log").find("resumed from") != std::string::npos, "ess-husky did not resume");
    r.check(test::slurp(m.run + "/logs/slam.log").find("resumed from") != std::string::npos, "ess-slam did not resume");
    r.check(test::slurp(m.run + "/logs/controller.log").find("continuing from the journal") != std::string::npos,
            "ess-controller did not continue from its journal");
    r.check(scans_before == 2, std::to_string(scans_before) + " scans before the kill");
    r.check(fs::exists(m.run + "/lcm.1.log"), "no second recording (lcm.1.log)");
    test::checkFinishedMission(r, m.run, 3);
    if (r.failed()) r.check(false, "ess-launch.log:\n" + launch_log);
    if (const char* keep = std::getenv("ESS_TEST_KEEP_RUNS")) {
      std::error_code ec;
      fs::copy(m.run, fs::path(keep) / "resume", fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
    }
  });
}
