// ess-nav as a process beside ess-husky --clock and ess-renderer, over udpm inside a private
// network namespace (issue #14): a goal in the cell world is confirmed and reached on the
// LOCALIZATION_POSE a stand-in in this test process publishes (a TEST FIXTURE for issue #12).
#include "../lcm/netns.hpp"
#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/bus.hpp"
#include "test_util.hpp"

#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/nav_status_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <optional>
#include <sys/wait.h>
#include <unistd.h>

using namespace ess;
using Clock = std::chrono::steady_clock;

namespace {
const std::string kSrc = ESS_SOURCE_DIR, kBin = ESS_BIN_DIR;

pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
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

void stop(pid_t pid) {
  kill(pid, SIGTERM);
  for (int k = 0; k < 100; ++k) {
    if (waitpid(pid, nullptr, WNOHANG) == pid) return;
    usleep(50000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}
}  // namespace

TEST(NavNetnsTest, ProcessesReachAGoalOnTheLocalizationPose) {
  ESS_IN_NETNS([](test::Report& r) {
    test::TempDir dir;
    const std::string ini = test::paramsOverriding(kSrc + "/params/deploy/nodes.ini", dir.str(), "nodes.ini",
                                                   {{"clock", "rate", "4"},
                                                    {"husky", "odometry_errors", "false"},
                                                    {"renderer", "camera_period_ms", "0"},
                                                    {"renderer", "map_period_s", "0"},
                                                    {"scanner.lidar", "pattern", "grid"},
                                                    {"scanner.lidar", "h_res_deg", "2.0"},
                                                    {"scanner.lidar", "v_res_deg", "2.0"}});
    const std::string world = kSrc + "/datasets/worlds/cell";
    lcm::LCM lcm;
    nodes::Bus bus(lcm, "test");
    std::optional<ess_msgs::nav_status_t> status;
    std::size_t poses = 0;
    bus.subscribe<ess_msgs::pose_cov_t>(msgs::kGroundTruthPose, [&](const ess_msgs::pose_cov_t& m) {
      ess_msgs::pose_cov_t l = m;  // the stand-in: the simulator's pose as the localization's
      bus.publish(msgs::kLocalizationPose, l);
      ++poses;
    });
    bus.subscribe<ess_msgs::nav_status_t>(msgs::kNavStatus, [&](const ess_msgs::nav_status_t& m) {
      if (m.goal_id == 1) status = m;
    });
    const pid_t husky = spawn({kBin + "/ess-husky", world, "--clock", "--params", ini}, dir / "husky.out");
    const pid_t renderer = spawn({kBin + "/ess-renderer", world, "--run-dir", dir / "run", "--params", ini}, dir / "renderer.out");
    const pid_t nav = spawn({kBin + "/ess-nav", world, "--params", ini}, dir / "nav.out");
    auto pump = [&](double s) {
      const auto end = Clock::now() + std::chrono::duration<double>(s);
      while (Clock::now() < end) lcm.handleTimeout(20);
    };
    const auto up = Clock::now() + std::chrono::seconds(30);
    while (poses <= 10 && Clock::now() < up) pump(0.1);  // the processes come up (slower on a loaded machine)
    pump(1.0);
    r.check(poses > 10, "no GROUND_TRUTH_POSE from ess-husky");
    ess_msgs::nav_goal_t g{};
    g.version = g.kVersion;
    g.goal_id = 1;
    g.x_m = -5.0;
    g.y_m = 0.0;
    g.tolerance_m = 0.3;
    const auto end = Clock::now() + std::chrono::seconds(60);
    while (Clock::now() < end && !(status && status->state != ess_msgs::nav_status_t::ACTIVE)) {
      if (!status) bus.publish(msgs::kNavGoal, g);  // until confirmed (a repeated id is ignored)
      pump(0.2);
    }
    r.check(status.has_value(), "no NAV_STATUS from ess-nav");
    if (status) r.check(status->state == ess_msgs::nav_status_t::REACHED, "goal 1 not reached: " + status->message);
    stop(nav);
    stop(renderer);
    stop(husky);
    if (r.failed()) r.check(false, "ess-nav log:\n" + test::slurp(dir / "nav.out"));
  });
}
