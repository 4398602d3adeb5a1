// ess-launch's supervisor as a process, inside a private network namespace (issue #11 items 4 and
// 16a): a restarted lcm-logger never overwrites what was recorded, and restarts decay.
#include "lcm/netns.hpp"
#include "test_util.hpp"

#include <lcm/lcm-cpp.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <regex>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

/// Waits (up to `timeout_s`) for `re` to match `file`; the match's first group, or "".
std::string waitFor(const std::string& file, const std::string& re, double timeout_s, int nth = 1) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  const std::regex r(re);
  while (Clock::now() < end) {
    const std::string s = ess::test::slurp(file);
    int k = 0;
    for (std::sregex_iterator it(s.begin(), s.end(), r), e; it != e; ++it)
      if (++k == nth) return it->size() > 1 ? (*it)[1].str() : it->str();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return "";
}

void publish(lcm::LCM& lcm, int n) {
  const std::string payload(1000, 'x');
  for (int i = 0; i < n; ++i) {
    lcm.publish("TEST_CHANNEL", payload.data(), static_cast<unsigned>(payload.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

std::uintmax_t sizeOf(const std::string& p) {
  std::error_code ec;
  const auto s = fs::file_size(p, ec);
  return ec ? 0 : s;
}

}  // namespace

// Item 4: killing lcm-logger loses nothing: the restarted one records to lcm.1.log, lcm.log keeps
// what it had; the restart is logged and counted in RUN_DIR/status.ini.
TEST(LaunchLoggerNetnsTest, ARestartedLoggerKeepsTheRecording) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    ess::test::writeText(dir / "d.ini",
                         "[deploy]\nname = t\nprocesses = sleeper\nlogger = true\n"
                         "[sleeper]\ncommand = sleep\nargs = 300\nheartbeat = false\n");
    const std::string run = dir / "run", log = run + "/logs/ess-launch.log";
    const pid_t l = ess::test::startTool("ess-launch", {dir / "d.ini", "--run-dir", run}, dir / "launch.out");
    lcm::LCM lcm;
    const std::string first = waitFor(log, "lcm-logger: started pid ([0-9]+)", 20);
    r.check(!first.empty(), "the logger did not start:\n" + ess::test::slurp(log));
    if (first.empty()) { kill(l, SIGKILL); ess::test::waitTool(l, 5); return; }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // subscribed
    std::uintmax_t recorded = 0;
    for (int i = 0; i < 50 && recorded < 100000; ++i) {
      publish(lcm, 20);
      std::this_thread::sleep_for(std::chrono::milliseconds(150));  // flushed every 100 ms
      recorded = sizeOf(run + "/lcm.log");
    }
    r.check(recorded >= 100000, "lcm.log holds only " + std::to_string(recorded) + " bytes");
    kill(std::stoi(first), SIGKILL);
    const std::string second = waitFor(log, "lcm-logger: started pid ([0-9]+)", 20, 2);
    r.check(!second.empty(), "the logger was not restarted:\n" + ess::test::slurp(log));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    publish(lcm, 50);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    r.check(sizeOf(run + "/lcm.log") >= recorded,
            "the restarted logger overwrote lcm.log: " + std::to_string(sizeOf(run + "/lcm.log")) + " of " +
                std::to_string(recorded) + " bytes left");
    r.check(sizeOf(run + "/lcm.1.log") > 0, "the restarted logger did not record to lcm.1.log");
    const std::string status = ess::test::slurp(run + "/status.ini");
    r.check(std::regex_search(status, std::regex("\\[lcm-logger\\][^\\[]*restarts = 1\n")), "status.ini:\n" + status);
    r.check(status.find("file = " + run + "/lcm.1.log") != std::string::npos, "status.ini:\n" + status);
    const std::string text = ess::test::slurp(log);
    r.check(text.find("lcm-logger: killed by Killed; restart 1/") != std::string::npos, "the kill was not logged:\n" + text);
    kill(l, SIGTERM);
    r.check(ess::test::waitTool(l, 20) == 0, "ess-launch did not stop cleanly");
  });
}

// Item 16a: restarts older than restart_window_s no longer count: a process that crashes every
// 0.7 s with a 1 s window and max_restarts = 2 is never given up (it used to be, after 2).
TEST(LaunchDecayNetnsTest, OldRestartsNoLongerCount) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    ess::test::writeText(dir / "d.ini",
                         "[deploy]\nname = t\nprocesses = crasher\nlogger = false\n"
                         "[crasher]\ncommand = sh\nargs = -c 'sleep 0.6; exit 3'\nheartbeat = false\n"
                         "respawn_delay_s = 0.1\nrespawn_delay_max_s = 0.1\nmax_restarts = 2\nrestart_window_s = 1\n");
    const std::string run = dir / "run", log = run + "/logs/ess-launch.log";
    const pid_t l = ess::test::startTool("ess-launch", {dir / "d.ini", "--run-dir", run, "--for-s", "5"}, dir / "launch.out");
    const int rc = ess::test::waitTool(l, 30);
    const std::string text = ess::test::slurp(log);
    r.check(rc == 0, "exit status " + std::to_string(rc) + ":\n" + text + ess::test::slurp(dir / "launch.out"));
    r.check(text.find("giving up") == std::string::npos, "given up although its restarts were old:\n" + text);
    const std::string fifth = waitFor(log, "crasher: exited with status 3; restart [12]/2 in 0.1 s \\(5 in all\\)", 0.1);
    r.check(!fifth.empty(), "no fifth restart counted in the window:\n" + text);
  });
}
