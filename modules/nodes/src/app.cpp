#include "ess/nodes/app.hpp"

#include "ess/common/cli.hpp"
#include "ess/io/params_file.hpp"
#include "ess/io/world_io.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>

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

std::string processName(const std::string& fallback) {
  const char* n = std::getenv("ESS_PROCESS_NAME");
  return (n && *n) ? std::string(n) : fallback;
}

void runLoop(Bus& bus, Heartbeat& hb, const std::function<std::int64_t()>& sim_now, const std::function<std::string()>& status,
             const std::function<void()>& idle) {
  hb.poll(sim_now(), status(), true);
  while (!stopRequested()) {
    bus.lcm().handleTimeout(100);
    hb.poll(sim_now(), status());
    if (idle) idle();
  }
}

void runLoop(Bus& bus, Heartbeat& hb, NodeTime& time, const std::function<std::string()>& status, const std::function<void()>& idle) {
  const auto* wall = dynamic_cast<const WallTime*>(&time);
  const int wait_ms = wall ? static_cast<int>(std::clamp<std::int64_t>(wall->tickUs() / 1000, 1, 100)) : 100;
  hb.poll(time.nowUs(), status(), true);
  while (!stopRequested()) {
    bus.lcm().handleTimeout(wait_ms);
    time.poll();
    hb.poll(time.nowUs(), status());
    if (idle) idle();
  }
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
