// ess-nav: the navigation process (issue #14): LOCALIZATION_POSE + LIDAR_SCAN in, CMD_VEL and
// NAV_STATUS out, NAV_GOAL / NAV_COMMAND handled by ess::nodes::NavNode.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"

#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-nav WORLD_DIR [--params FILE] [--url URL] [--clock-source sim|wall]

The navigation (thesis Sec. 2.5, 2.6). It builds the traversability grid from LIDAR_SCAN, the
points placed with LOCALIZATION_POSE (never with the scan's sensor_position, the simulator's
truth), plans a path by A* with a cost near obstacles and follows it with MRPT's reactive
navigation (PTGs of the Husky) on CMD_VEL. NAV_GOAL is answered on NAV_STATUS: ACTIVE (the
confirmation), then REACHED, or FAILED with a reason (unreachable, blocked, timeout, stuck: with
the first safe checkpoint); a goal outside the map or in an obstacle, a second goal while one is
active, a stale pose get FAILED at once. NAV_COMMAND cancels a goal or clears the map. Without a
LOCALIZATION_POSE for [nav] stale_pose_ms the base is stopped and the goal holds.
WORLD_DIR gives the map's extent (the hall); its objects are not read (the map is the LiDAR's).
Options:
  --params FILE  process parameters, section [nav] (default params/deploy/nodes.ini)
  --url URL      LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  --clock-source S  sim: follow SIM_CLOCK; wall: the system's steady clock (the field)
                   (default [clock] source)
Exit status: 0 ok (stopped by SIGINT/SIGTERM), 1 error, 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"params", "url", "clock-source"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one WORLD_DIR");
    const auto P = ess::nodes::readNodesParams(params_file);
    const auto scene = ess::nodes::loadScene(a.positional()[0]);
    auto cfg = P.nav;
    cfg.map_x_min_m = scene.hall.x_min_m - 0.5;
    cfg.map_x_max_m = scene.hall.x_max_m + 0.5;
    cfg.map_y_min_m = scene.hall.y_min_m - 0.5;
    cfg.map_y_max_m = scene.hall.y_max_m + 0.5;
    cfg.clock = ess::nodes::clockOption(P, a.get("clock-source", ""));
    const std::string url = a.get("url", ess::msgs::lcmUrl());
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-nav");
    ess::nodes::Bus bus(lcm, name);
    ess::nodes::NavNode nav(bus, cfg);
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": map ", nav.grid().nx(), " x ", nav.grid().ny(), " cells, clock ", ess::nodes::toString(cfg.clock.source), ", LCM ", url);
    ess::nodes::runLoop(bus, hb, nav.time(), [&] { return ess::log::cat(nav.active() ? "driving" : "idle", ", ", nav.scansUsed(), " scans"); });
    ess::log::info(name, ": stopped");
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-nav: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-nav: ", e.what());
    return 1;
  }
}
