#pragma once
// ess-launch's sheriff: starts the processes of a deployment (and only those), in order of their
// dependencies, with their arguments and environment; logs each one's stdout/stderr with
// timestamps to its own file; respawns a crashed process with back-off up to a limit; restarts a
// process whose heartbeat falls silent; runs lcm-logger for the run; and stops everything (stop
// signal, grace time, SIGKILL of the process group) on SIGINT/SIGTERM. Nothing that arrives over
// LCM can make it run anything: it only reads heartbeat_t to watch liveness.

#include "ess/launch/deployment.hpp"

namespace ess::launch {

/// Exit status of run() when a process was given up (max_restarts reached).
constexpr int kGaveUp = 3;

/// Runs the deployment until SIGINT/SIGTERM (or `for_s` > 0 wall seconds). Returns 0 after a
/// clean stop, kGaveUp when a process was given up (max_restarts) before the stop.
int run(const Deployment& d, double for_s);

}  // namespace ess::launch
