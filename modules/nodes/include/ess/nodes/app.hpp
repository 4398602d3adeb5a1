#pragma once
// What the ess-husky / ess-leica / ess-renderer mains share: the stop signals, the world, the
// process parameter file (params/deploy/nodes.ini), and the loop.

#include "ess/nodes/bus.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/params.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/world/scene.hpp"

#include <functional>
#include <string>

namespace ess::nodes {

/// SIGINT/SIGTERM set the stop flag (the loop ends, the process exits 0).
void installStopSignals();
bool stopRequested();
/// Makes stopRequested() true, as a signal would (a process that decides to end: runLoop returns).
void requestStop();
/// The signal that requested the stop (0: none yet).
int stopSignal();

/// io::loadWorld + world::buildScene.
world::Scene loadScene(const std::string& world_dir);

/// Reads params/deploy/nodes.ini (every section, every key checked; errors name FILE:LINE) and
/// applies the shared [robot] and [scanner.*] values to the processes' configs.
NodesParams readNodesParams(const std::string& path);

/// The process name: ESS_PROCESS_NAME (set by ess-launch) or `fallback`.
std::string processName(const std::string& fallback);
/// The state file of the process `name` under ess-launch: ESS_RUN_DIR/<name>.state ("" without
/// ESS_RUN_DIR), from which a respawned ess-husky or ess-slam resumes.
std::string processStateFile(const std::string& name);
/// The launch a process runs under (ESS_LAUNCH_ID, set by ess-launch; "" without).
std::string launchId();
/// Whether a state file written by a process of launch `saved_launch` under parent
/// `saved_parent` is one to resume from: the same launch id (ess-launch, also after `--resume`),
/// or without ids the same parent process.
bool sameLaunch(const std::string& saved_launch, long saved_parent);

/// With faults injected and under ess-launch: the bus's fault counts to
/// ESS_RUN_DIR/faults/<process>-<pid>.json (atomically), at most once a second unless `force`
/// (the loops call it; ess-launch merges the files into RUN_DIR/faults.json).
void writeFaultStats(const Bus& bus, bool force = false);

/// Handles messages and polls the heartbeat until a stop signal; `idle` is called every loop.
void runLoop(Bus& bus, Heartbeat& hb, const std::function<std::int64_t()>& sim_now,
             const std::function<std::string()>& status, const std::function<void()>& idle = {});
/// The same for a node with its own clock: `time` is polled every loop (the wall clock ticks
/// there, the loop then waits at most one tick for a message) and gives the heartbeat its time.
void runLoop(Bus& bus, Heartbeat& hb, NodeTime& time, const std::function<std::string()>& status,
             const std::function<void()>& idle = {});

/// [clock] source and wall_tick_ms, with a --clock-source word (sim | wall; "" keeps the file's)
/// over the source; a bad word is a UsageError.
NodeClockConfig clockOption(const NodesParams& p, const std::string& word);

}  // namespace ess::nodes
