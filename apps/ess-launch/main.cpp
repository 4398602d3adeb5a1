// ess-launch: starts and watches the processes of a deployment file (params/deploy/*.ini).
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/launch/deployment.hpp"
#include "ess/launch/supervisor.hpp"

#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-launch DEPLOY.ini [--run-dir DIR [--resume]] [--set NAME=VALUE ...] [--fault KEY=VALUE ...] [--for-s T] [--dry-run]

Starts the processes DEPLOY.ini names, and only those (params/deploy/sim.ini: the simulated
platform; field.ini: the robot), in the order of their dependencies, each with its arguments and
environment (plus LCM_DEFAULT_URL, ESS_PROCESS_NAME, ESS_RUN_DIR), in its own process group.
Each process's stdout and stderr go, line by line with UTC timestamps, to RUN_DIR/logs/<name>.log;
lcm-logger records the run to RUN_DIR/lcm.log (replay: lcm-logplayer RUN_DIR/lcm.log). A process
that exits or dies is restarted after a back-off that doubles up to a cap, at most max_restarts
times; one whose heartbeat (HEARTBEAT, heartbeat_t) stays silent is stopped and restarted.
SIGINT/SIGTERM stop everything in reverse order: the stop signal, the grace time, then SIGKILL of
the process group; processes also die with the launcher (PR_SET_PDEATHSIG). Nothing arriving over
LCM can make ess-launch run a command. docs/deploy.md describes the file.
Options:
  --run-dir DIR      the run directory (default $(root)/runs/<name>-<date-time>)
  --set NAME=VALUE   set $(NAME) (overrides [vars]); repeatable as --set=A=1,B=2
  --resume           go on with the run in --run-dir DIR after the launcher itself died (a power
                     loss): its launch id (DIR/launch.id) again, so ess-husky and ess-slam resume
                     from their state files and ess-controller from its journal
  --for-s T          stop everything after T wall seconds (default: until SIGINT/SIGTERM)
  --fault KEY=VALUE  a [faults] key over the file's (fault injection: drop, delay, blackout,
                     scan_fail, kill_period_s, ...; see --print-params); as --fault=A=1,B=2;
                     what was injected goes to RUN_DIR/faults.json
  --dry-run          print the resolved processes and exit
  --print-params     print the file's effective keys (units, defaults, meanings) and exit;
                     an unknown section or key is an error naming FILE:LINE
Exit status: 0 clean stop, 3 a process was given up (max_restarts reached), 1 error, 2 usage.
)";
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "dry-run", "print-params", "resume"}, {"run-dir", "set", "for-s", "fault"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    if (a.positional().size() != 1) throw ess::UsageError("expected one DEPLOY.ini");
    if (a.flag("print-params")) { std::cout << ess::launch::printDeployFile(a.positional()[0]); return 0; }
    const auto vars = ess::launch::parseVarOverrides(a.get("set", ""));
    auto d = ess::launch::readDeployment(a.positional()[0], vars, a.get("run-dir", ""), a.get("fault", ""));
    if (a.flag("resume")) d.launch_id = ess::launch::resumeLaunchId(a.has("run-dir") ? d.run_dir : "");
    if (a.flag("dry-run")) {
      ess::launch::describe(d, std::cout);
      return 0;
    }
    return ess::launch::run(d, a.number("for-s", 0.0));
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-launch: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "ess-launch: " << e.what() << "\n";
    return 1;
  }
}
