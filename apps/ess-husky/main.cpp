// ess-husky: the robot base over LCM. In simulation a differential-drive model on the world's
// hall (MRPT CVehicleSimul_DiffDriven), optionally also the simulation clock.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/io/params_file.hpp"
#include "ess/nodes/app.hpp"

#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-husky WORLD_DIR [--params FILE] [--clock] [--until-s T] [--url URL]

The simulated Husky base on LCM (thesis Sec. 2.2): follows SIM_CLOCK, integrates CMD_VEL with a
differential-drive model (at most 1 m/s and 3 m/s^2; stops when commands stop for
[husky] cmd_timeout_s), stops and reports on BASE_STATE when it touches a wall, a pillar or an
object of WORLD_DIR's hall, and publishes GROUND_TRUTH_POSE (simulation only), ODOMETRY (wheel
odometry with seeded drift) and BASE_STATE.
Options:
  --params FILE  process parameters, sections [husky] and [clock] (default params/deploy/nodes.ini)
  --clock        also publish the simulation clock SIM_CLOCK per [clock] (rate, step, lockstep)
  --until-s T    with --clock: stop after T simulated seconds (default: run until SIGINT/SIGTERM)
  --url URL      LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
Heartbeat on HEARTBEAT as ESS_PROCESS_NAME (default ess-husky). SIGINT/SIGTERM stop it (exit 0).
Exit status: 0 stopped, 1 error (bad world or parameters, LCM not available), 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "clock", "print-params"}, {"params", "url", "until-s"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one WORLD_DIR");
    const auto P = ess::nodes::readNodesParams(params_file);
    const auto scene = ess::nodes::loadScene(a.positional()[0]);
    auto cfg = P.husky;
    cfg.start_pose = P.startPose(scene.hall.start_xy);
    const std::string url = a.get("url", ess::msgs::lcmUrl());
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-husky");
    ess::nodes::Bus bus(lcm, name);
    cfg.state_file = ess::nodes::processStateFile(name);  // under ess-launch: a respawn resumes from it
    ess::nodes::HuskySim husky(bus, cfg, ess::nodes::CollisionMap::fromScene(scene));
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": start (", cfg.start_pose.x(), ", ", cfg.start_pose.y(), "), LCM ", url);
    auto status = [&] {
      const auto& s = husky.base().state();
      return ess::log::cat("x=", s.gt_pose.x(), " y=", s.gt_pose.y(), s.collided ? " collided" : "");
    };
    if (a.flag("clock")) {
      auto clock_cfg = P.clock;
      clock_cfg.start_utime = husky.resumeUtime();  // a respawned base goes on with its run's time
      ess::nodes::SimClock clock(bus, clock_cfg);
      const double until = a.number("until-s", -1.0);
      clock.run([] { return !ess::nodes::stopRequested(); }, until < 0 ? -1 : static_cast<std::int64_t>(until * 1e6),
                [&] { hb.poll(clock.nowUs(), status()); ess::nodes::writeFaultStats(bus); });
    } else {
      ess::nodes::runLoop(bus, hb, [&] { return husky.time().nowUs(); }, status);
    }
    ess::log::info(name, ": stopped");
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-husky: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-husky: ", e.what());
    return 1;
  }
}
