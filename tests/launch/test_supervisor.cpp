// ess-launch's supervisor as a process, inside a private network namespace (issue #11 items 4 and
// 16a): a restarted lcm-logger never overwrites what was recorded, and restarts decay; (items 1
// and 16) it accepts only authenticated, fresh heartbeats of the start it made, and restarts a
// process whose heartbeat says FAILED (stalled) for longer than heartbeat_timeout_s.
#include "ess/msgs/channels.hpp"
#include "ess/nodes/bus.hpp"
#include "lcm/netns.hpp"
#include "test_util.hpp"

#include <ess_msgs/heartbeat_t.hpp>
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
  for (;;) {  // once at least
    const std::string s = ess::test::slurp(file);
    int k = 0;
    for (std::sregex_iterator it(s.begin(), s.end(), r), e; it != e; ++it)
      if (++k == nth) return it->size() > 1 ? (*it)[1].str() : it->str();
    if (Clock::now() >= end) return "";
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

void publish(lcm::LCM& lcm, int n) {
  const std::string payload(1000, 'x');
  for (int i = 0; i < n; ++i) {
    lcm.publish("TEST_CHANNEL", payload.data(), static_cast<unsigned>(payload.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

/// The test child publishing authenticated heartbeats (tests/launch/heartbeat_child.cpp).
const std::string kHeartbeatChild = std::string(ESS_BIN_DIR) + "/../tests/ess-test-heartbeat";

/// Starts ess-launch on a deployment of one process `name` (the INI lines of its section).
pid_t launchOne(ess::test::TempDir& dir, const std::string& name, const std::string& section) {
  ess::test::writeText(dir / "d.ini", "[deploy]\nname = t\nprocesses = " + name + "\nlogger = false\n[" + name + "]\n" + section);
  return ess::test::startTool("ess-launch", {dir / "d.ini", "--run-dir", dir / "run"}, dir / "launch.out");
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

// Issue #15: a process with ends_deployment that exits by itself with status 0 (the controller at
// END OF EXPERIMENT) ends the deployment: the others are stopped, ess-launch exits 0 long before
// --for-s; one that exits with an error is respawned as usual.
TEST(LaunchEndNetnsTest, AnEndsDeploymentProcessThatExitsZeroStopsEverything) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    ess::test::writeText(dir / "d.ini",
                         "[deploy]\nname = t\nprocesses = worker flaky ender\nlogger = false\n"
                         "[worker]\ncommand = sleep\nargs = 60\nheartbeat = false\n"
                         "[flaky]\ncommand = sh\nargs = -c 'sleep 0.2; exit 3'\nheartbeat = false\nends_deployment = true\n"
                         "respawn_delay_s = 0.1\nmax_restarts = 100\n"
                         "[ender]\ncommand = sh\nargs = -c 'sleep 1.5; exit 0'\nheartbeat = false\nends_deployment = true\n");
    const std::string run = dir / "run", log = run + "/logs/ess-launch.log";
    const auto t0 = Clock::now();
    const pid_t l = ess::test::startTool("ess-launch", {dir / "d.ini", "--run-dir", run, "--for-s", "50"}, dir / "launch.out");
    const int rc = ess::test::waitTool(l, 40);
    const double took = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::string text = ess::test::slurp(log);
    r.check(rc == 0, "exit status " + std::to_string(rc) + ":\n" + text);
    r.check(took < 20, "ess-launch ran " + std::to_string(took) + " s: the end did not stop it\n" + text);
    r.check(text.find("ender: exited with status 0: it ends the deployment") != std::string::npos, "the end is not logged:\n" + text);
    r.check(text.find("flaky: exited with status 3; restart") != std::string::npos, "an error exit was not respawned:\n" + text);
    r.check(text.find("worker: stopping: Terminated") != std::string::npos, "the worker was not stopped:\n" + text);
  });
}

// Item 1: a heartbeat with the right name and pid but without the auth of the child's key (here
// forged by the test for a child that sends none) does not make it ready nor keep it alive: it
// is restarted after startup_timeout_s, and the rejections are counted (status.ini) and logged.
TEST(LaunchHeartbeatNetnsTest, AForgedHeartbeatKeepsNoSilentChildAlive) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    const pid_t l = launchOne(dir, "sleeper", "command = sleep\nargs = 300\nstartup_timeout_s = 2\nrespawn_delay_s = 0.1\n");
    const std::string log = dir / "run/logs/ess-launch.log";
    const std::string pid = waitFor(log, "sleeper: started pid ([0-9]+)", 20);
    r.check(!pid.empty(), "the sleeper did not start:\n" + ess::test::slurp(log));
    lcm::LCM lcm;
    ess::nodes::Bus bus(lcm, "forger");
    ess_msgs::heartbeat_t h;
    h.version = h.kVersion;
    h.process = "sleeper";
    h.pid = pid.empty() ? 0 : std::stoi(pid);
    h.health = h.OK;
    h.token = 77;
    std::string second;
    for (int i = 0; i < 100 && second.empty(); ++i) {  // 10 s at most
      h.seq = i;
      h.wall_utime = ess::nodes::wallMicros();
      h.progress = i;
      h.auth = 0x5eed0000 + i;
      bus.publish(ess::msgs::kHeartbeat, h);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      second = waitFor(log, "sleeper: started pid ([0-9]+)", 0, 2);
    }
    const std::string text = ess::test::slurp(log);
    r.check(text.find("sleeper: first heartbeat") == std::string::npos, "a forged heartbeat was accepted:\n" + text);
    r.check(text.find("sleeper: no heartbeat within") != std::string::npos, "the silent sleeper was not stopped:\n" + text);
    r.check(!second.empty(), "the silent sleeper was not restarted:\n" + text);
    r.check(!waitFor(dir / "run/status.ini", "rejected_heartbeats = ([1-9][0-9]*)", 2).empty(),
            "status.ini counts no rejected heartbeat:\n" + ess::test::slurp(dir / "run/status.ini"));
    kill(l, SIGTERM);
    r.check(ess::test::waitTool(l, 20) == 0, "ess-launch did not stop cleanly");
    const std::string out = ess::test::slurp(dir / "launch.out");
    r.check(out.find("sleeper: heartbeat rejected (auth)") != std::string::npos, "the rejection was not logged:\n" + out);
  });
}

// Item 1: an authenticated heartbeat replayed (its seq seen already) keeps no stopped child alive.
TEST(LaunchHeartbeatNetnsTest, AReplayedHeartbeatKeepsNoSilentChildAlive) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    lcm::LCM lcm;
    ess::nodes::Bus bus(lcm, "replayer");
    std::vector<ess_msgs::heartbeat_t> seen;
    bus.subscribe<ess_msgs::heartbeat_t>(ess::msgs::kHeartbeat, [&](const ess_msgs::heartbeat_t& h) {
      if (h.process == "child") seen.push_back(h);
    });
    const pid_t l = launchOne(dir, "child", "command = " + kHeartbeatChild + "\nheartbeat_timeout_s = 1.5\nrespawn_delay_s = 0.1\n");
    const std::string log = dir / "run/logs/ess-launch.log";
    r.check(!waitFor(log, "child: (first heartbeat)", 20).empty(), "the child's heartbeat was not accepted:\n" + ess::test::slurp(log));
    const auto until = Clock::now() + std::chrono::seconds(2);
    while (Clock::now() < until) lcm.handleTimeout(50);
    r.check(seen.size() >= 3, "the test saw " + std::to_string(seen.size()) + " heartbeats of the child");
    r.check(ess::test::slurp(log).find("child: heartbeat silent") == std::string::npos, "a heartbeating child was stopped");
    const pid_t child = seen.empty() ? 0 : seen.back().pid;
    if (child > 0) kill(child, SIGSTOP);
    std::string second;
    for (int i = 0; i < 100 && second.empty() && !seen.empty(); ++i) {  // 10 s at most
      bus.publish(ess::msgs::kHeartbeat, seen[static_cast<std::size_t>(i) % seen.size()]);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      second = waitFor(log, "child: started pid ([0-9]+)", 0, 2);
    }
    const std::string text = ess::test::slurp(log);
    r.check(text.find("child: heartbeat silent") != std::string::npos, "the stopped child was not found silent:\n" + text);
    r.check(!second.empty(), "the stopped child was not restarted:\n" + text);
    kill(l, SIGTERM);
    r.check(ess::test::waitTool(l, 20) == 0, "ess-launch did not stop cleanly");
  });
}

// Item 16: a child whose (authenticated) heartbeat says FAILED "stalled: ..." for longer than
// heartbeat_timeout_s is stopped and restarted like a silent one, the status given as the reason.
TEST(LaunchHeartbeatNetnsTest, AStalledChildIsRestarted) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    const pid_t l = launchOne(dir, "staller", "command = " + kHeartbeatChild + "\nargs = failed\nheartbeat_timeout_s = 1\nrespawn_delay_s = 0.1\n");
    const std::string log = dir / "run/logs/ess-launch.log";
    const std::string second = waitFor(log, "staller: started pid ([0-9]+)", 20, 2);
    const std::string text = ess::test::slurp(log);
    r.check(text.find("staller: first heartbeat") != std::string::npos, "the staller's heartbeat was not accepted:\n" + text);
    r.check(text.find("staller: stalled: 10 clock ticks not handled for 11 s; test: sending") != std::string::npos,
            "the staller was not stopped for its stall:\n" + text);
    r.check(!second.empty(), "the staller was not restarted:\n" + text);
    kill(l, SIGTERM);
    r.check(ess::test::waitTool(l, 20) == 0, "ess-launch did not stop cleanly");
  });
}

// Item 1: authenticated heartbeats under another token than the start's first (another start's)
// are not the child's: it is found silent and restarted.
TEST(LaunchHeartbeatNetnsTest, HeartbeatsOfAnotherTokenKeepNoChildAlive) {
  ESS_IN_NETNS([](ess::test::Report& r) {
    ess::test::TempDir dir;
    const pid_t l = launchOne(dir, "child", "command = " + kHeartbeatChild + "\nargs = newtoken\nheartbeat_timeout_s = 1\nrespawn_delay_s = 0.1\n");
    const std::string log = dir / "run/logs/ess-launch.log";
    const std::string second = waitFor(log, "child: started pid ([0-9]+)", 20, 2);
    const std::string text = ess::test::slurp(log);
    r.check(text.find("child: first heartbeat") != std::string::npos, "the child's heartbeat was not accepted:\n" + text);
    r.check(text.find("child: heartbeat silent") != std::string::npos, "the child was not found silent:\n" + text);
    r.check(!second.empty(), "the child was not restarted:\n" + text);
    kill(l, SIGTERM);
    r.check(ess::test::waitTool(l, 20) == 0, "ess-launch did not stop cleanly");
    const std::string out = ess::test::slurp(dir / "launch.out");
    r.check(out.find("child: heartbeat rejected (another token)") != std::string::npos, "the rejection was not logged:\n" + out);
  });
}
