// ess-teleop: the operator's game pad (issue #14), ess::nodes::TeleopNode on LCM.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/params_file.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"

#include <csignal>
#include <iostream>
#include <memory>

namespace {
const char* kUsage = R"(usage: ess-teleop [--device /dev/input/jsN | --keyboard | --replay FILE] [--params FILE] [--url URL]
       [--clock-source sim|wall]

The operator's game pad (thesis Sec. 3.5.2), an Xbox 360 pad under the Linux joystick interface:
RT held is the safety (nothing else counts without it); A: scan finished; B: resume the paused
experiment; X: drive to the start and pause; Y: stop, the current position is the target SP;
Start: clear the navigation's local map; LT: stop when pressed, TELEOP while held, autonomous
again on release; LB or RB held + left stick: drive, stop on release. It publishes the pad on
TELEOP (ess-controller reads the buttons) and drives on CMD_VEL as source "teleop", which the base
obeys over the autonomy. A pad that disappears stops the base.
  --device PATH  the joystick (default [teleop] device)
  --keyboard     the terminal's keys: r RT (toggle), t LT (toggle), w s a d drive, space stop,
                 1 2 3 4 A B X Y, 0 Start, q quit
  --replay FILE  a recorded js_event stream (the device's bytes), in simulated time
  --params FILE  process parameters, section [teleop] (default params/deploy/nodes.ini)
  --url URL      LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  --clock-source S  sim: follow SIM_CLOCK; wall: the system's steady clock (the field)
                   (default [clock] source)
Exit status: 0 ok, 1 error (e.g. no joystick), 2 usage error, 3 the pad disappeared.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params", "keyboard"}, {"params", "url", "device", "replay", "clock-source"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    if (!a.positional().empty()) throw ess::UsageError("no positional arguments expected");
    const auto P = ess::nodes::readNodesParams(params_file);
    std::unique_ptr<ess::nodes::PadSource> source;
    if (a.flag("keyboard")) source = std::make_unique<ess::nodes::KeyboardPad>();
    else if (a.has("replay")) {
      const std::string text = ess::io::readFile(a.get("replay", ""));
      source = std::make_unique<ess::nodes::RecordedPadStream>(std::vector<std::uint8_t>(text.begin(), text.end()), true, a.get("replay", ""));
    } else source = std::make_unique<ess::nodes::JoystickDevice>(a.get("device", P.teleop_device));
    const std::string url = a.get("url", ess::msgs::lcmUrl());
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-teleop");
    ess::nodes::Bus bus(lcm, name);
    auto cfg = P.teleop;
    cfg.clock = ess::nodes::clockOption(P, a.get("clock-source", ""));
    ess::nodes::TeleopNode teleop(bus, cfg, *source);
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": pad ", source->describe(), ", clock ", ess::nodes::toString(cfg.clock.source), ", LCM ", url);
    ess::nodes::runLoop(bus, hb, teleop.time(), [&] { return std::string(teleop.padLost() ? "pad lost" : "pad ok"); },
                        [&] { if (teleop.padLost()) std::raise(SIGTERM); });  // the pad is gone: end (exit 3)
    return teleop.padLost() ? 3 : 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-teleop: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-teleop: ", e.what());
    return 1;
  }
}
