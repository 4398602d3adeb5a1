// ess-leica: the terrestrial-scanner trigger over LCM (simulation: the Embree scanner simulation
// on the world's mesh), and a client that requests one scan.
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/io/params_file.hpp"
#include "ess/nodes/app.hpp"

#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_request_t.hpp>

#include <chrono>
#include <iostream>
#include <unistd.h>

namespace {
const char* kUsage = R"(usage: ess-leica WORLD_DIR --out DIR [--params FILE] [--url URL]
       ess-leica request [--name STEM] [--id N] [--timeout-s T] [--url URL]

The terrestrial scanner (Leica BLK360, thesis Sec. 2.3, 3.5.2, 5.1). On SCAN_REQUEST it refuses
(SCAN_FAILED with a reason: busy, moving, no pose, a bad or existing name) or accepts, reports
SCAN_PROGRESS as the head turns through [leica] sectors over [leica] duration_s of simulated time,
simulates the scan where the scanner truly stands (the simulator's GROUND_TRUTH_POSE + [robot]
terrestrial_height_m) on WORLD_DIR's mesh, writes DIR/<stem>.<format> atomically (temporary file,
fsync, rename) with the robot's estimated pose (LOCALIZATION_POSE; [leica] pose_source) and a
checksum (meta "checksum"), the truth (true pose, labels) beside it in <stem>.truth, and then
publishes SCAN_DONE (path, point count, checksum).
Moving during the scan fails it. Stale temporary files of a killed writer are removed at start.

`request` publishes one SCAN_REQUEST and waits for its SCAN_DONE (prints the path, exit 0) or
SCAN_FAILED (prints the reason, exit 3); no answer within T wall seconds (default 600): exit 4.
Options:
  --params FILE  process parameters, section [leica] (default params/deploy/nodes.ini)
  --url URL      LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
Exit status: 0 ok, 1 error, 2 usage error, 3 scan refused/failed, 4 no answer.
)";

int request(const ess::Args& a) {
  const std::string url = a.get("url", ess::msgs::lcmUrl());
  lcm::LCM lcm(url);
  if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
  ess::nodes::Bus bus(lcm, "ess-leica-request");
  const std::int64_t id = a.integer("id", static_cast<long long>(ess::nodes::wallMicros() % 1000000000LL));
  int rc = -1;
  bus.subscribe<ess_msgs::scan_done_t>(ess::msgs::kScanDone, [&](const ess_msgs::scan_done_t& m) {
    if (m.request_id != id) return;
    std::cout << m.path << "\n" << m.num_points << " points, " << m.checksum << "\n";
    rc = 0;
  });
  bus.subscribe<ess_msgs::scan_failed_t>(ess::msgs::kScanFailed, [&](const ess_msgs::scan_failed_t& m) {
    if (m.request_id != id) return;
    std::cerr << "ess-leica request: refused: " << m.reason << "\n";
    rc = 3;
  });
  ess_msgs::scan_request_t r;
  r.version = r.kVersion;
  r.utime = 0;
  r.request_id = id;
  r.requester = "ess-leica request";
  r.name = a.get("name", "");
  if (!bus.publish(ess::msgs::kScanRequest, r)) throw ess::UsageError("bad request (--name must be a word)");
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.number("timeout-s", 600.0));
  ess::nodes::installStopSignals();
  while (rc < 0 && !ess::nodes::stopRequested() && std::chrono::steady_clock::now() < end) lcm.handleTimeout(100);
  return rc < 0 ? 4 : rc;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"params", "url", "out", "name", "id", "timeout-s"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    if (a.positional().size() == 1 && a.positional()[0] == "request") return request(a);
    if (a.positional().size() != 1) throw ess::UsageError("expected one WORLD_DIR");
    if (!a.has("out")) throw ess::UsageError("--out DIR is required");
    const auto P = ess::nodes::readNodesParams(params_file);
    const ess::sim::ScanSpec spec = ess::sim::terrestrialSpec(P.sensors);
    auto cfg = P.leica;
    cfg.out_dir = a.get("out", "");
    const auto scene = ess::nodes::loadScene(a.positional()[0]);
    const auto mesh = ess::sim::MeshScene::fromScene(scene);
    const std::string url = a.get("url", ess::msgs::lcmUrl());
    lcm::LCM lcm(url);
    if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
    const std::string name = ess::nodes::processName("ess-leica");
    ess::nodes::Bus bus(lcm, name);
    ess::nodes::SimScanBackend backend(mesh, spec);
    ess::nodes::SimTruthPose truth(bus, cfg.sensor_height_m, mesh.bounds());  // the simulator's side
    backend.simulateAt(&truth);
    ess::nodes::LeicaNode leica(bus, cfg, backend);
    ess::nodes::Heartbeat hb(bus, name);
    ess::nodes::installStopSignals();
    ess::log::info(name, ": ", mesh.numTriangles(), " triangles, scans to ", cfg.out_dir, ", LCM ", url);
    std::int64_t now = 0;
    bus.subscribe<ess_msgs::sim_clock_t>(ess::msgs::kSimClock, [&](const ess_msgs::sim_clock_t& m) { now = m.utime; });
    ess::nodes::runLoop(bus, hb, [&] { return now; },
                        [&] { return ess::log::cat(leica.busy() ? "scanning" : "idle", ", ", leica.done(), " done"); });
    ess::log::info(name, ": stopped");
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-leica: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-leica: ", e.what());
    return 1;
  }
}
