// The processes as processes, over udpm inside a private network namespace: the launcher starts
// a deployment, restarts a process killed with SIGKILL and stops everything on SIGTERM leaving no
// orphan; end to end, the simulated robot drives a few metres, a scan is requested and found on
// disk, and the run's LCM log replays with lcm-logplayer; a killed scanner leaves no partial file.
#include "ess/bridge/convert.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/bus.hpp"
#include "netns.hpp"
#include "rigs.hpp"
#include "test_util.hpp"

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/image_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_progress_t.hpp>
#include <ess_msgs/scan_request_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>
#include <ess_msgs/wheel_odom_t.hpp>

#include <array>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <dirent.h>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <thread>

using namespace ess;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kSrc = ESS_SOURCE_DIR;
const std::string kBin = ESS_BIN_DIR;

pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execvp(a[0], a.data());
    _exit(127);
  }
  return pid;
}

/// Waits for `pid` up to `timeout_s`; its exit status, or -1 (still running: killed) / -2 (signal).
int waitExit(pid_t pid, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (Clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(-pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

bool until(lcm::LCM& lcm, const std::function<bool()>& done, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (Clock::now() > end) return false;
    lcm.handleTimeout(20);
  }
  return true;
}

/// Running (a zombie waiting for its reaper is not).
bool alive(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s;
  if (!std::getline(in, s)) return false;
  const auto rp = s.rfind(')');
  return rp != std::string::npos && rp + 2 < s.size() && s[rp + 2] != 'Z';
}

/// Every process whose process group is one of `groups`.
std::vector<pid_t> membersOf(const std::set<pid_t>& groups) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string n = e.path().filename().string();
    if (n.empty() || !std::isdigit(static_cast<unsigned char>(n[0]))) continue;
    std::ifstream in(e.path() / "stat");
    std::string s;
    std::getline(in, s);
    const auto rp = s.rfind(')');
    if (rp == std::string::npos) continue;
    std::istringstream rest(s.substr(rp + 2));
    char state;
    int ppid, pgrp;
    rest >> state >> ppid >> pgrp;
    if (state != 'Z' && groups.count(pgrp)) out.push_back(std::stoi(n));
  }
  return out;
}

/// The test's process parameters: fast clock, short light scans, a light LiDAR.
std::string writeNodesIni(const test::TempDir& dir, double rate) {
  return test::paramsOverriding(kSrc + "/params/deploy/nodes.ini", dir.str(), "nodes.ini",
                                {{"clock", "rate", std::to_string(rate)},
                                 {"husky", "odometry_errors", "false"},
                                 {"leica", "duration_s", "2"},
                                 {"renderer", "map_period_s", "1"},
                                 {"renderer", "camera_period_ms", "500"},
                                 {"scanner.lidar", "pattern", "grid"},
                                 {"scanner.lidar", "h_res_deg", "1.0"},
                                 {"scanner.lidar", "v_res_deg", "2.0"},
                                 {"scanner.terrestrial", "h_res_deg", "1.0"},
                                 {"scanner.terrestrial", "v_res_deg", "1.0"}});
}

std::string writeDeploy(const test::TempDir& dir) {
  std::string d = test::slurp(kSrc + "/params/deploy/sim.ini");
  // The platform only (no mission: these tests drive and scan themselves); $(root) the repository.
  for (const char* m : {"nav", "planner", "controller"})
    d = std::regex_replace(d, std::regex(std::string("\\[") + m + "\\]\n"), std::string("[") + m + "]\nenabled = false\n");
  d = std::regex_replace(d, std::regex("\\[deploy\\]\n"), "[deploy]\nroot = " + kSrc + "\n");
  d = std::regex_replace(d, std::regex("respawn_delay_s = 1\n"), "respawn_delay_s = 0.3\n");
  d = std::regex_replace(d, std::regex("grace_s = 5\n"), "grace_s = 1\n");
  d = std::regex_replace(d, std::regex("heartbeat_timeout_s = 10\n"), "heartbeat_timeout_s = 2\n");  // the renderer
  const std::string p = dir / "sim.ini";
  test::writeText(p, d);
  return p;
}

struct Launch {
  pid_t pid;
  std::string run_dir;
};

Launch startLaunch(const test::TempDir& dir, double rate) {
  const std::string nodes = writeNodesIni(dir, rate), deploy = writeDeploy(dir);
  Launch l;
  l.run_dir = dir / "run";
  l.pid = spawn({kBin + "/ess-launch", deploy, "--run-dir", l.run_dir, "--set",
                 "bin=" + kBin + ",params=" + nodes + ",world=" + kSrc + "/datasets/worlds/cell,prior=" + kSrc +
                     "/datasets/worlds/cell,markers=" + kSrc + "/params/markers/cell.ini"},
                dir / "launch.out");
  return l;
}

struct Watch {
  std::map<std::string, pid_t> pid_of;
  std::set<pid_t> pids;
  std::optional<bridge::PoseWithCov> pose, loc;  // the simulator's, the localization's
  std::vector<bridge::PoseWithCov> locs;          // every LOCALIZATION_POSE
  std::optional<ess_msgs::controller_state_t> state;
  std::vector<ess_msgs::scan_done_t> done;
  std::vector<ess_msgs::scan_failed_t> failed;
  std::vector<ess_msgs::scan_progress_t> progress;
  std::size_t lidar = 0, images = 0, localization = 0;
  explicit Watch(nodes::Bus& bus) {
    bus.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [this](const ess_msgs::pose_cov_t& m) {
      ++localization;
      loc = *bridge::fromLcm(m);
      locs.push_back(*loc);
    });
    bus.subscribe<ess_msgs::heartbeat_t>(msgs::kHeartbeat, [this](const ess_msgs::heartbeat_t& h) {
      pid_of[h.process] = h.pid;
      pids.insert(h.pid);
    });
    bus.subscribe<ess_msgs::pose_cov_t>(msgs::kGroundTruthPose, [this](const ess_msgs::pose_cov_t& m) { pose = *bridge::fromLcm(m); });
    bus.subscribe<ess_msgs::controller_state_t>(msgs::kBaseState, [this](const ess_msgs::controller_state_t& m) { state = m; });
    bus.subscribe<ess_msgs::scan_done_t>(msgs::kScanDone, [this](const ess_msgs::scan_done_t& m) { done.push_back(m); });
    bus.subscribe<ess_msgs::scan_failed_t>(msgs::kScanFailed, [this](const ess_msgs::scan_failed_t& m) { failed.push_back(m); });
    bus.subscribe<ess_msgs::scan_progress_t>(msgs::kScanProgress, [this](const ess_msgs::scan_progress_t& m) { progress.push_back(m); });
    bus.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [this](const ess_msgs::lidar_scan_t&) { ++lidar; });
    bus.subscribe<ess_msgs::image_t>(msgs::kCameraImage, [this](const ess_msgs::image_t&) { ++images; });
  }
  bool allUp() const { return pid_of.count("husky") && pid_of.count("leica") && pid_of.count("renderer"); }
};

std::set<pid_t> startedPids(const std::string& launch_log) {
  std::set<pid_t> out;
  const std::string s = test::slurp(launch_log);
  std::regex re("started pid ([0-9]+)");
  for (std::sregex_iterator it(s.begin(), s.end(), re), e; it != e; ++it) out.insert(std::stoi((*it)[1]));
  return out;
}

void publishRequest(nodes::Bus& bus, std::int64_t id, const std::string& name) {
  bus.publish(msgs::kScanRequest, test::scanRequest(id, name));
}

}  // namespace

TEST(LaunchNetnsTest, RestartsAKilledProcessAndStopsAllOnSigterm) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    lcm::LCM lcm;
    nodes::Bus bus(lcm, "test");
    Watch w(bus);
    const Launch l = startLaunch(dir, 4.0);
    r.check(until(lcm, [&] { return w.allUp(); }, 40), "not every process sent a heartbeat");
    if (r.failed()) {
      kill(l.pid, SIGTERM);
      waitExit(l.pid, 20);
      r.check(false, test::slurp(l.run_dir + "/logs/ess-launch.log"));
      return;
    }
    const pid_t husky = w.pid_of["husky"];
    kill(husky, SIGKILL);
    r.check(until(lcm, [&] { return w.pid_of["husky"] != husky; }, 20), "the killed husky was not restarted");
    const std::string log = test::slurp(l.run_dir + "/logs/ess-launch.log");
    r.check(log.find("husky: killed by Killed") != std::string::npos, "the launcher did not log the kill:\n" + log);
    r.check(log.find("restart 1/5") != std::string::npos, "the launcher did not log the restart");
    // The respawned base resumes from its state file (pose and time), not from the start at 0.
    r.check(until(lcm, [&] { return test::slurp(l.run_dir + "/logs/husky.log").find("resumed from") != std::string::npos; }, 10),
            "the respawned husky did not resume:\n" + test::slurp(l.run_dir + "/logs/husky.log"));
    // A silent process (stopped: alive but no heartbeat) is stopped and restarted.
    const pid_t renderer = w.pid_of["renderer"];
    kill(renderer, SIGSTOP);
    r.check(until(lcm, [&] { return w.pid_of["renderer"] != renderer; }, 20), "the silent renderer was not restarted");
    r.check(test::slurp(l.run_dir + "/logs/ess-launch.log").find("renderer: heartbeat silent") != std::string::npos,
            "the launcher did not log the silence");
    kill(l.pid, SIGTERM);
    const int rc = waitExit(l.pid, 30);
    r.check(rc == 0, "ess-launch exit status " + std::to_string(rc));
    auto pids = startedPids(l.run_dir + "/logs/ess-launch.log");
    r.check(pids.size() >= 5, "expected at least 5 starts (logger, 3 processes, 1 restart)");
    for (pid_t p : w.pids) pids.insert(p);
    for (pid_t p : pids) r.check(!alive(p), "process " + std::to_string(p) + " is still alive after the stop");
    r.check(membersOf(pids).empty(), "a process of a launched group survived the stop");
    // Per-process logs with timestamps.
    const std::string hl = test::slurp(l.run_dir + "/logs/husky.log");
    r.check(std::regex_search(hl, std::regex("^20[0-9]{2}-[0-9]{2}-[0-9]{2}T[0-9:.]+Z \\[err\\] ")), "husky.log lines lack timestamps:\n" + hl);
  });
}

// A required process given up (a lockstep participant: the clock would wait for it forever) ends
// the deployment: everything is stopped and ess-launch exits 3, saying why.
TEST(LaunchNetnsTest, ARequiredProcessGivenUpEndsTheDeployment) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    test::writeText(dir / "d.ini",
                    "[deploy]\nname = t\nprocesses = sleeper crasher\nlogger = false\n"
                    "[sleeper]\ncommand = sleep\nargs = 300\nheartbeat = false\n"
                    "[crasher]\ncommand = sh\nargs = -c 'exit 3'\nheartbeat = false\nrequired = true\n"
                    "respawn_delay_s = 0.1\nrespawn_delay_max_s = 0.2\nmax_restarts = 2\n");
    const pid_t l = spawn({kBin + "/ess-launch", dir / "d.ini", "--run-dir", dir / "run"}, dir / "launch.out");
    const int rc = waitExit(l, 30);
    const std::string log = test::slurp(dir / "run/logs/ess-launch.log");
    r.check(rc == 3, "ess-launch exit status " + std::to_string(rc) + " (3 expected):\n" + log);
    r.check(log.find("a required process is given up") != std::string::npos, "no reason in the log:\n" + log);
    for (pid_t p : startedPids(dir / "run/logs/ess-launch.log")) r.check(!alive(p), "process " + std::to_string(p) + " still runs");
  });
}

TEST(LaunchNetnsTest, BacksOffGivesUpAndItsChildrenDieWithIt) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    test::writeText(dir / "d.ini",
                    "[deploy]\nname = t\nprocesses = sleeper crasher\nlogger = false\n"
                    "[sleeper]\ncommand = sleep\nargs = 300\nheartbeat = false\n"
                    "[crasher]\ncommand = sh\nargs = -c 'echo boom; exit 3'\nheartbeat = false\n"
                    "respawn_delay_s = 0.1\nrespawn_delay_max_s = 0.4\nmax_restarts = 3\n");
    const pid_t l = spawn({kBin + "/ess-launch", dir / "d.ini", "--run-dir", dir / "run"}, dir / "launch.out");
    // 0.1 + 0.2 + 0.4 s of back-off, then given up: waited for (up to 20 s on a loaded machine).
    std::string log;
    for (int i = 0; i < 200 && log.find("giving up") == std::string::npos; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      log = test::slurp(dir / "run/logs/ess-launch.log");
    }
    r.check(log.find("crasher: exited with status 3; restart 1/3 in 0.1 s") != std::string::npos, "no first back-off:\n" + log);
    r.check(log.find("restart 3/3 in 0.4 s") != std::string::npos, "the back-off did not double up to its cap:\n" + log);
    r.check(log.find("giving up") != std::string::npos, "not given up after max_restarts:\n" + log);
    r.check(test::slurp(dir / "run/logs/crasher.log").find("[out] boom") != std::string::npos, "crasher.log lacks its stdout");
    const auto pids = startedPids(dir / "run/logs/ess-launch.log");
    kill(l, SIGKILL);  // no chance to clean up: the children must die anyway (PR_SET_PDEATHSIG)
    waitExit(l, 5);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    for (pid_t p : pids) r.check(!alive(p), "process " + std::to_string(p) + " outlived the SIGKILLed launcher");
  });
}

TEST(SimClockNetnsTest, LockstepRunsAreIdentical) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    // Odometry drift on: seeded, so also identical.
    test::paramsOverriding(kSrc + "/params/deploy/nodes.ini", dir.str(), "nodes.ini",
                           {{"clock", "rate", "0"}, {"clock", "lockstep", "true"}, {"clock", "participants", "husky test"}});
    auto once = [&](std::vector<std::array<double, 5>>& trace) {
      lcm::LCM lcm;
      nodes::Bus bus(lcm, "test");
      std::optional<ess_msgs::wheel_odom_t> odo;
      bus.subscribe<ess_msgs::wheel_odom_t>(msgs::kOdometry, [&](const ess_msgs::wheel_odom_t& m) { odo = m; });
      bool finished = false;
      // The test is a participant: on each tick it commands by the simulated time, then acks.
      nodes::SimTime t(bus, [&](std::int64_t u, std::int64_t) {
        bridge::VelocityCommand c;
        c.utime = u;
        c.v_mps = u < 1'000'000 ? 0.8 : 0.4;
        c.w_radps = u < 1'000'000 ? 0.0 : 0.5;
        bus.publish(msgs::kCmdVel, bridge::toLcm(c));
        if (odo) trace.push_back({static_cast<double>(u), odo->x_m, odo->y_m, odo->yaw_rad, odo->v_mps});
        if (u >= 2'000'000) finished = true;
      });
      setenv("ESS_PROCESS_NAME", "husky", 1);
      const pid_t h = spawn({kBin + "/ess-husky", kSrc + "/datasets/worlds/cell", "--params", dir / "nodes.ini", "--clock", "--until-s", "2.0"},
                            dir / "husky.out");
      unsetenv("ESS_PROCESS_NAME");
      r.check(until(lcm, [&] { return finished; }, 60), "the lockstep run did not reach 2 s");
      r.check(waitExit(h, 20) == 0, "ess-husky --until-s did not end cleanly");
    };
    std::vector<std::array<double, 5>> a, b;
    once(a);
    once(b);
    r.check(a.size() > 150, "too short a trace: " + std::to_string(a.size()));
    r.check(a == b, "two lockstep runs differ");
    if (!a.empty()) r.check(std::hypot(a.back()[1] - a.front()[1], a.back()[2] - a.front()[2]) > 0.5, "the robot did not move");
  });
}

TEST(EndToEndNetnsTest, DrivesScansFindsTheFileAndTheLogReplays) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    lcm::LCM lcm;
    nodes::Bus bus(lcm, "test");
    Watch w(bus);
    const Launch l = startLaunch(dir, 4.0);
    r.check(until(lcm, [&] { return w.allUp() && w.pose; }, 40), "the platform did not come up");
    if (r.failed()) {
      kill(l.pid, SIGTERM);
      waitExit(l.pid, 20);
      return;
    }
    const Eigen::Vector3d start = w.pose->pose.translation();
    // Drive +x at 0.6 m/s until 2 m from the start (the clock runs 4x real time).
    bool far = false;
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (!far && Clock::now() < end) {
      bridge::VelocityCommand c;
      c.v_mps = 0.6;
      c.source = "test";
      bus.publish(msgs::kCmdVel, bridge::toLcm(c));
      until(lcm, [] { return false; }, 0.05);
      far = (w.pose->pose.translation() - start).norm() > 2.0;
      if (w.state && w.state->collided) break;
    }
    r.check(far, "the robot did not drive 2 m");
    r.check(!(w.state && w.state->collided), "the robot collided: " + (w.state ? w.state->detail : std::string()));
    bridge::VelocityCommand stop;
    bus.publish(msgs::kCmdVel, bridge::toLcm(stop));
    r.check(until(lcm, [&] { return w.state && !w.state->moving; }, 10), "the robot did not stop");
    until(lcm, [] { return false; }, 0.2);
    const Eigen::Vector3d at = w.pose->pose.translation();
    // The scan gets the localization's pose: wait until ess-slam has caught up with the stop (not
    // in lockstep here, it may lag on a loaded machine).
    const std::int64_t stopped_us = w.pose->utime;
    r.check(until(lcm, [&] { return w.loc && w.loc->utime >= stopped_us; }, 20), "ess-slam did not catch up with the stop");
    publishRequest(bus, 42, "e2e");
    r.check(until(lcm, [&] { return !w.done.empty() || !w.failed.empty(); }, 30), "no SCAN_DONE or SCAN_FAILED");
    r.check(w.failed.empty(), w.failed.empty() ? "" : "scan failed: " + w.failed[0].reason);
    if (!w.done.empty()) {
      const auto& d = w.done[0];
      r.check(d.path == l.run_dir + "/scans/e2e.pcd", "unexpected path " + d.path);
      r.check(fs::exists(d.path), "the scan file is missing");
      const auto scan = io::readScan(d.path);
      r.check(bridge::scanChecksum(scan) == d.checksum, "checksum mismatch");
      r.check(static_cast<std::int64_t>(scan.returns()) == d.num_points, "point count mismatch");
      // The pose written is ess-slam's estimate: the LOCALIZATION_POSE of the standing robot (not
      // in lockstep here: on a loaded machine ess-slam drops scans and its estimate may be some cm
      // off the truth; its accuracy is the slam benchmark's), and the truth file has where the
      // scanner truly stood.
      double off_loc = 1e9;  // to the nearest LOCALIZATION_POSE of the standing robot
      for (const auto& p : w.locs)
        if (p.utime >= stopped_us) off_loc = std::min(off_loc, (scan.pose.translation() - p.pose.translation()).head<2>().norm());
      r.check(off_loc < 0.001, "the scan's pose is no LOCALIZATION_POSE of the standing robot: " + std::to_string(off_loc) + " m away");
      const double off = (scan.pose.translation().head<2>() - at.head<2>()).norm();
      r.check(off < 0.5, "scan pose is not where the robot stands: " + std::to_string(off) + " m away");
      r.check(scan.pose_kind == io::PoseKind::Estimated, "the scan's pose is not the localization's estimate");
      const auto truth = io::readScanTruth(io::truthPathOf(d.path));
      r.check((truth.pose.translation().head<2>() - at.head<2>()).norm() < 0.02, "the truth file's pose is not the true one");
      r.check(w.progress.size() >= 3, "too few progress messages");
    }
    r.check(w.lidar >= 5, "too few LiDAR scans: " + std::to_string(w.lidar));
    r.check(fs::exists(l.run_dir + "/map.png"), "no map.png");
    // An image is 0.9 MB of UDP fragments: on a loaded machine (CI beside a demo) some are lost
    // before the test's socket is read; one must come within 15 s more.
    r.check(w.images >= 1 || until(lcm, [&] { return w.images >= 1; }, 15), "no CAMERA_IMAGE");
    r.check(w.localization >= 3, "too few LOCALIZATION_POSE (ess-slam): " + std::to_string(w.localization));
    kill(l.pid, SIGTERM);
    r.check(waitExit(l.pid, 30) == 0, "ess-launch did not stop cleanly");
    r.check(fs::exists(l.run_dir + "/slam/summary.json") && fs::exists(l.run_dir + "/slam/trajectory.tum"), "ess-slam wrote no outputs");
    // Replay: SCAN_DONE 42 comes back from the log.
    const std::string logf = l.run_dir + "/lcm.log";
    r.check(fs::exists(logf) && fs::file_size(logf) > 1000, "no lcm.log");
    Watch replay(bus);
    const pid_t player = spawn({"lcm-logplayer", "-s", "8", logf}, dir / "player.out");
    r.check(until(lcm, [&] { return !replay.done.empty(); }, 40), "the replay did not bring SCAN_DONE back");
    if (!replay.done.empty()) r.check(replay.done[0].request_id == 42 && replay.done[0].path == l.run_dir + "/scans/e2e.pcd", "wrong replayed SCAN_DONE");
    kill(player, SIGTERM);
    waitExit(player, 10);
  });
}

TEST(LeicaNetnsTest, AKilledScannerLeavesNoPartialFile) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    test::paramsOverriding(kSrc + "/params/deploy/nodes.ini", dir.str(), "nodes.ini",
                           {{"leica", "duration_s", "0.05"}, {"leica", "pose_source", "ground_truth"}, {"scanner.terrestrial", "h_res_deg", "0.2"},
                            {"scanner.terrestrial", "v_res_deg", "0.2"}});
    const std::string out = dir / "scans";
    lcm::LCM lcm;
    nodes::Bus bus(lcm, "test");
    Watch w(bus);
    // The test is the clock and the base: ticks every 10 ms of wall time, the robot standing.
    std::int64_t t_us = 0, tick = 0;
    auto pump = [&](double seconds) {
      const auto end = Clock::now() + std::chrono::duration<double>(seconds);
      while (Clock::now() < end) {
        ess_msgs::sim_clock_t c;
        c.version = c.kVersion;
        c.utime = t_us;
        c.step_us = 10000;
        c.tick = tick++;
        c.rate = 1;
        c.lockstep = false;
        c.paused = false;
        bus.publish(msgs::kSimClock, c);
        bridge::PoseWithCov p;
        p.utime = t_us;
        p.pose = bridge::fromPlanar(0.0, 3.5, 0.0);
        bus.publish(msgs::kGroundTruthPose, bridge::toLcm(p));  // the pose (pose_source ground_truth) and where it scans
        t_us += 10000;
        lcm.handleTimeout(10);
      }
    };
    auto scans = [&] {
      std::vector<std::string> v;
      if (fs::exists(out))
        for (const auto& e : fs::directory_iterator(out)) v.push_back(e.path().filename().string());
      return v;
    };
    // Requests a scan and waits for its WRITING progress. A request can be lost on a loaded machine
    // (multicast right after the process came up): it is sent again while no progress has come.
    auto requestUntilWriting = [&](std::int64_t id, const std::string& name, double pump_s) {
      auto last = Clock::now();
      publishRequest(bus, id, name);
      return until(lcm, [&] {
        pump(pump_s);
        if (w.progress.empty() && Clock::now() - last > std::chrono::seconds(2)) {
          publishRequest(bus, id, name);
          last = Clock::now();
        }
        return !w.progress.empty() && w.progress.back().state == ess_msgs::scan_progress_t::STATE_WRITING;
      }, 60);
    };
    // Time acquisition + write once (WRITING progress -> SCAN_DONE), then kill at fractions of it
    // so that some kills land in the simulation and some in the write.
    double t_write_ms = 0;
    {
      const pid_t leica = spawn({kBin + "/ess-leica", kSrc + "/datasets/worlds/cell", "--out", out, "--params", dir / "nodes.ini"}, dir / "leica.out");
      r.check(until(lcm, [&] { pump(0.02); return w.pid_of.count("ess-leica") && w.pid_of["ess-leica"] == leica; }, 30), "ess-leica did not come up");
      w.progress.clear();
      w.done.clear();
      r.check(requestUntilWriting(1000, "calibration", 0.005), "no WRITING progress:\n" + test::slurp(dir / "leica.out"));
      const auto t0 = Clock::now();
      r.check(until(lcm, [&] { pump(0.005); return !w.done.empty(); }, 30), "no SCAN_DONE for the calibration scan");
      t_write_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      kill(leica, SIGTERM);
      waitExit(leica, 10);
      fs::remove(out + "/calibration.pcd");
      fs::remove(out + "/calibration.truth");
    }
    std::vector<double> kill_after_ms;
    for (double f : {0.0, 0.45, 0.6, 0.7, 0.8, 0.9}) kill_after_ms.push_back(f * t_write_ms);
    int caught_writing = 0;
    for (std::size_t k = 0; k < kill_after_ms.size(); ++k) {
      const pid_t leica = spawn({kBin + "/ess-leica", kSrc + "/datasets/worlds/cell", "--out", out, "--params", dir / "nodes.ini"}, dir / "leica.out");
      w.pid_of.erase("ess-leica");
      r.check(until(lcm, [&] { pump(0.02); return w.pid_of.count("ess-leica") && w.pid_of["ess-leica"] == leica; }, 30), "ess-leica did not come up");
      w.progress.clear();
      // Kill once it starts acquiring/writing (the WRITING progress), after a delay.
      r.check(requestUntilWriting(static_cast<std::int64_t>(k + 1), "killed", 0.01), "no WRITING progress:\n" + test::slurp(dir / "leica.out"));
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(kill_after_ms[k]));
      kill(leica, SIGKILL);
      waitExit(leica, 10);
      // Allowed: a temporary file (removed at the next start), or the final file only when whole
      // (killed between the rename and SCAN_DONE). Never a partial file under the final name.
      {
        std::string names;
        for (const auto& n : scans()) names += " " + n;
        std::fprintf(stderr, "killed at +%.0f of %.0f ms after WRITING: files [%s ]\n", kill_after_ms[k], t_write_ms, names.c_str());
        if (names.find(".tmp-") != std::string::npos) ++caught_writing;
      }
      for (const auto& n : scans()) {
        if (n.find(".tmp-") != std::string::npos) continue;
        if (n == "killed.truth") {  // written before the scan: whole when present
          try {
            io::readScanTruth(out + "/killed.truth");
          } catch (const std::exception& e) {
            r.check(false, std::string("a partial truth file under the final name: ") + e.what());
          }
          fs::remove(out + "/killed.truth");
          continue;
        }
        r.check(n == "killed.pcd", "an unexpected file after a kill at +" + std::to_string(kill_after_ms[k]) + " ms: " + n);
        if (n != "killed.pcd") continue;
        try {
          const auto s = io::readScan(out + "/killed.pcd");
          r.check(s.meta.count("checksum") && s.meta.at("checksum") == bridge::scanChecksum(s), "a renamed file is not whole");
        } catch (const std::exception& e) {
          r.check(false, std::string("a partial scan file under the final name: ") + e.what());
        }
        fs::remove(out + "/killed.pcd");
      }
    }
    std::fprintf(stderr, "%d of %zu kills caught the writer with its temporary file open\n", caught_writing, kill_after_ms.size());
    // A fresh start removes the stale temporary files, then scans normally.
    const pid_t leica = spawn({kBin + "/ess-leica", kSrc + "/datasets/worlds/cell", "--out", out, "--params", dir / "nodes.ini"}, dir / "leica.out");
    w.pid_of.erase("ess-leica");
    r.check(until(lcm, [&] { pump(0.02); return w.pid_of.count("ess-leica") && w.pid_of["ess-leica"] == leica; }, 30), "ess-leica did not come up again");
    r.check(scans().empty(), "stale temporary files were not removed");
    w.done.clear();
    publishRequest(bus, 99, "whole");
    r.check(until(lcm, [&] { pump(0.01); return !w.done.empty(); }, 30), "no SCAN_DONE");
    if (!w.done.empty()) r.check(bridge::scanChecksum(io::readScan(w.done[0].path)) == w.done[0].checksum, "checksum mismatch");
    kill(leica, SIGTERM);
    r.check(waitExit(leica, 10) == 0, "ess-leica did not stop on SIGTERM");
  });
}
