#include "ess/nodes/app.hpp"

#include "ess/common/cli.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/params_file.hpp"
#include "ess/io/world_io.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>

namespace ess::nodes {
namespace {
std::atomic<int> g_stop{0};
void onSignal(int s) { g_stop = s; }
}  // namespace

void installStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

bool stopRequested() { return g_stop.load() != 0; }
void requestStop() { g_stop = -1; }
int stopSignal() { return g_stop.load(); }

world::Scene loadScene(const std::string& world_dir) {
  const auto w = io::loadWorld(world_dir);
  return world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
}

NodesParams readNodesParams(const std::string& path) {
  NodesParams p = io::readParams<NodesParams>(path);
  p.applySensors();
  return p;
}

std::string processStateFile(const std::string& name) {
  const char* d = std::getenv("ESS_RUN_DIR");
  return (d && *d) ? std::string(d) + "/" + name + ".state" : std::string();
}

std::string launchId() {
  const char* d = std::getenv("ESS_LAUNCH_ID");
  return d ? std::string(d) : std::string();
}

bool sameLaunch(const std::string& saved_launch, long saved_parent) {
  const std::string id = launchId();
  return !id.empty() ? saved_launch == id : saved_launch.empty() && saved_parent == static_cast<long>(::getppid());
}

std::string processName(const std::string& fallback) {
  const char* n = std::getenv("ESS_PROCESS_NAME");
  return (n && *n) ? std::string(n) : fallback;
}

namespace {
int waitMs(const Bus& bus, int wait_ms) {
  const int due = bus.msUntilDue();
  return due < 0 ? wait_ms : std::min(wait_ms, due);
}
}  // namespace

void writeFaultStats(const Bus& bus, bool force) {
  static std::int64_t last_us = 0;
  if (!bus.faults()) return;
  const char* d = std::getenv("ESS_RUN_DIR");
  if (!d || !*d) return;
  const std::int64_t now = steadyMicros();
  if (!force && now - last_us < 1000000) return;
  last_us = now;
  try {
    const std::string dir = std::string(d) + "/faults";
    std::filesystem::create_directories(dir);
    io::writeFileAtomic(dir + "/" + bus.process() + "-" + std::to_string(::getpid()) + ".json", bus.faults()->json(bus.process()));
  } catch (const std::exception& e) {
    static bool warned = false;
    if (!warned) ess::log::warn(bus.process(), ": cannot write the fault counts: ", e.what());
    warned = true;
  }
}

void runLoop(Bus& bus, Heartbeat& hb, const std::function<std::int64_t()>& sim_now, const std::function<std::string()>& status,
             const std::function<void()>& idle) {
  hb.poll(sim_now(), status(), true);
  while (!stopRequested()) {
    bus.lcm().handleTimeout(waitMs(bus, 100));
    bus.deliverDue();
    hb.poll(sim_now(), status());
    writeFaultStats(bus);
    if (idle) idle();
  }
  writeFaultStats(bus, true);
  if (bus.faults()) ess::log::info(bus.process(), ": faults injected: ", bus.faults()->summary());
}

void runLoop(Bus& bus, Heartbeat& hb, NodeTime& time, const std::function<std::string()>& status, const std::function<void()>& idle) {
  const auto* wall = dynamic_cast<const WallTime*>(&time);
  const int wait_ms = wall ? static_cast<int>(std::clamp<std::int64_t>(wall->tickUs() / 1000, 1, 100)) : 100;
  hb.poll(time.nowUs(), status(), true);
  while (!stopRequested()) {
    bus.lcm().handleTimeout(waitMs(bus, wait_ms));
    bus.deliverDue();
    time.poll();
    hb.poll(time.nowUs(), status());
    writeFaultStats(bus);
    if (idle) idle();
  }
  writeFaultStats(bus, true);
  if (bus.faults()) ess::log::info(bus.process(), ": faults injected: ", bus.faults()->summary());
}

NodeClockConfig clockOption(const NodesParams& p, const std::string& word) {
  NodeClockConfig c = p.node_clock;
  if (word.empty()) return c;
  try {
    c.source = parseClockSource(word);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--clock-source: ") + e.what());
  }
  return c;
}

}  // namespace ess::nodes
