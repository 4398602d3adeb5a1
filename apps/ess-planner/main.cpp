// ess-planner: ESS online on the robot (issue #15), ess::nodes::PlannerNode on LCM.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/planner.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pk_plan.hpp"

#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-planner --world PRIOR --run-dir DIR [--params FILE] [--mission-params FILE]
       [--url URL]

ESS on the robot (thesis Sec. 3.4): the Prior-Knowledge SPs planned on the digital twin
(PRIOR: a world directory, voxelized at [pk] resolution_m, or an OctoMap .bt), then Next-Best-Scan on the dynamic model built
from the LiDAR (LIDAR_SCAN placed at LOCALIZATION_POSE with the [robot] LiDAR mount: never the
scan's sensor_position nor GROUND_TRUTH_POSE, the simulator's truth). It answers the controller's
NEXT_SP_REQUEST on NEXT_SP_REPLY: GO x, y, or DONE with the reason (the controller drives back
to the start: END OF EXPERIMENT). The next SP is computed while the terrestrial scan runs
(MISSION_STATE SCANNING / SCAN_REQUEST); an SP the navigation refuses or cannot reach is
skipped with its reason (Sec. 5.3.1). Writes DIR/sps.csv (status scanned | skipped, reason),
DIR/planner.json and DIR/sps.png after every SP and at the end.
Options:
  --params FILE          process parameters, section [planner] and [robot] (default
                         params/deploy/nodes.ini); the start is [husky] start_x_m / start_y_m or
                         the world's, as the controller's
  --mission-params FILE  the mission ([pk], [nbs], [offline]: strategy, total_scans, pk_sps,
                         lidar_spacing_m, ...) read as ess-offline reads it (default params/ess.ini)
  --url URL              LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  --print-params         print the effective values of both files
Exit status: 0 ok (stopped by SIGINT/SIGTERM), 1 error (e.g. the PK phase fails), 2 usage error.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"params", "mission-params", "world", "run-dir", "url"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    const std::string mission_file = a.get("mission-params", ess::defaultParamsPath("ess.ini"));
    if (a.flag("print-params")) {
      std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file) << "\n"
                << ess::io::printParams<ess::pipeline::EssParams>(mission_file);
      return 0;
    }
    if (!a.positional().empty()) throw ess::UsageError("unexpected argument '" + a.positional()[0] + "'");
    if (!a.has("world")) throw ess::UsageError("--world PRIOR is required");
    if (!a.has("run-dir")) throw ess::UsageError("--run-dir DIR is required");
    const auto P = ess::nodes::readNodesParams(params_file);
    const auto O = ess::pipeline::readEssParams(mission_file).offline();
    const auto mission = ess::pipeline::missionConfigOf(O, ess::pipeline::offlineScanners(O));
    auto cfg = P.planner;
    cfg.lidar_spacing_m = O.lidar_spacing_m;
    const auto prior = ess::pipeline::loadPrior(a.get("world", ""), O.resolution_m);
    if (!prior.has_start && !P.start_x_m) throw ess::UsageError("an OctoMap prior has no start: set [husky] start_x_m and start_y_m");
    const Eigen::Vector3d start = P.startPose(prior.start_xy);
    const std::string url = a.get("url", ess::msgs::lcmUrl()), dir = a.get("run-dir", "");
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-planner");
    ess::nodes::Bus bus(lcm, name);
    ess::nodes::PlannerNode node(bus, cfg, *prior.grid, start.head<2>(), mission, dir);
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": ", ess::mission::toString(mission.strategy), ", ", mission.total_scans, " scans, ", node.core().pkPlan().size(),
                   " PK SPs; run dir ", dir, ", LCM ", url);
    ess::nodes::runLoop(bus, hb, [&] { return node.latestUtime(); },
                        [&] { return ess::log::cat(node.core().scans().size(), " scans, ", node.core().skipped().size(), " skipped",
                                                   node.finished() ? ", finished" : ""); });
    node.writeOutputs();
    ess::log::info(name, ": stopped after ", node.core().scans().size(), " scans");
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-planner: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-planner: ", e.what());
    return 1;
  }
}
