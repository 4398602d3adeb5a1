#pragma once
// What the ess-husky / ess-leica / ess-renderer mains share: the stop signals, the world, the
// [section] readers of the process parameter file (params/deploy/nodes.ini), and the loop.

#include "ess/nodes/bus.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/ini.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/world/scene.hpp"

#include <functional>
#include <string>

namespace ess::nodes {

/// SIGINT/SIGTERM set the stop flag (the loop ends, the process exits 0).
void installStopSignals();
bool stopRequested();
/// The signal that requested the stop (0: none yet).
int stopSignal();

/// io::loadWorld + world::buildScene.
world::Scene loadScene(const std::string& world_dir);

/// [clock]: rate (sim s per wall s, 0 = as fast as possible), step_ms, lockstep, participants.
SimClockConfig readClockConfig(const Ini& ini);
/// [husky]: limits, radius, odometry drift, seed, command timeout; start from the world unless
/// start_x_m/start_y_m/start_yaw_deg are given.
HuskyConfig readHuskyConfig(const Ini& ini, const world::Scene& scene);
/// [leica]: duration_s, sectors, sensor_height_m, res_deg, format, seed.
LeicaConfig readLeicaConfig(const Ini& ini, sim::ScanSpec& spec);
/// [renderer]: lidar (os0_128 | lidar), lidar_period_ms, lidar_height_m, noise, camera_period_ms,
/// map_period_s.
RendererConfig readRendererConfig(const Ini& ini, sim::ScanSpec& lidar, bool& noise);

/// The process name: ESS_PROCESS_NAME (set by ess-launch) or `fallback`.
std::string processName(const std::string& fallback);

/// Handles messages and polls the heartbeat until a stop signal; `idle` is called every loop.
void runLoop(Bus& bus, Heartbeat& hb, const std::function<std::int64_t()>& sim_now,
             const std::function<std::string()>& status, const std::function<void()>& idle = {});

}  // namespace ess::nodes
