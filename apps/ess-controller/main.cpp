// ess-controller: the mission-state controller (issue #14), ess::nodes::ControllerNode on LCM.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"

#include <filesystem>
#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-controller WORLD_DIR --run-dir DIR [--params FILE] [--url URL] [--no-autostart]
       [--clock-source sim|wall] [--exit-at-end]

The high-level mission-state machine of thesis Sec. 3.5.1 / Fig. 3.8: IDLE, SCANNING, READY TO
MOVE, MOVING, STUCK, STOPPED, GOING BACK, TELEOP, END OF EXPERIMENT. It asks the planner for the
next SP (NEXT_SP_REQUEST / NEXT_SP_REPLY), drives there through the navigation (NAV_GOAL,
NAV_STATUS, NAV_COMMAND), triggers the Leica (SCAN_REQUEST, SCAN_DONE), follows the operator's
game pad (TELEOP), publishes MISSION_STATE and logs every transition with its cause. It keeps
DIR/controller.journal.json (written atomically after every transition): started again on the
same DIR it continues where it stood. At the end it writes DIR/mission_timeline.png.
WORLD_DIR gives the start (the world's start unless [husky] start_x_m / start_y_m).
Options:
  --params FILE   process parameters, section [controller] (default params/deploy/nodes.ini)
  --url URL       LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  --no-autostart  wait for button B instead of starting once a LOCALIZATION_POSE arrives
  --clock-source S  sim: follow SIM_CLOCK; wall: the system's steady clock (the field)
                   (default [clock] source)
  --exit-at-end   exit (status 0) once the mission has ended in END OF EXPERIMENT and is IDLE at
                  the start again (a deployment's ends_deployment process)
Exit status: 0 ok (stopped by SIGINT/SIGTERM, or the end with --exit-at-end), 1 error (e.g. a bad
journal), 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params", "no-autostart", "exit-at-end"}, {"params", "url", "run-dir", "clock-source"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one WORLD_DIR");
    if (!a.has("run-dir")) throw ess::UsageError("--run-dir DIR is required");
    const auto P = ess::nodes::readNodesParams(params_file);
    const auto scene = ess::nodes::loadScene(a.positional()[0]);
    const std::string dir = a.get("run-dir", "");
    std::filesystem::create_directories(dir);
    auto cfg = P.controller;
    cfg.journal_path = dir + "/controller.journal.json";
    if (a.flag("no-autostart")) cfg.autostart = false;
    cfg.clock = ess::nodes::clockOption(P, a.get("clock-source", ""));
    const Eigen::Vector3d start = P.startPose(scene.hall.start_xy);
    const std::string url = a.get("url", ess::msgs::lcmUrl());
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-controller");
    ess::nodes::Bus bus(lcm, name);
    ess::nodes::ControllerNode ctl(bus, cfg, start.head<2>());
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": start (", start.x(), ", ", start.y(), "), journal ", cfg.journal_path, ", clock ", ess::nodes::toString(cfg.clock.source), ", LCM ", url);
    const bool exit_at_end = a.flag("exit-at-end");
    auto ended = [&] {
      for (const auto& t : ctl.transitions())
        if (t.to == ess::navigation::MissionState::EndOfExperiment) return ctl.state() == ess::navigation::MissionState::Idle;
      return false;
    };
    ess::nodes::runLoop(bus, hb, ctl.time(), [&] { return std::string(ess::navigation::toString(ctl.state())); },
                        [&] { if (exit_at_end && ended()) ess::nodes::requestStop(); });
    ctl.writeTimeline(dir + "/mission_timeline.png");
    ess::log::info(name, ": stopped in ", ess::navigation::toString(ctl.state()));
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-controller: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-controller: ", e.what());
    return 1;
  }
}
