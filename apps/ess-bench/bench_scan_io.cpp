#include "bench_scan_io.hpp"

#include "ess/io/legacy_scan_io.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/sim/sensor_config.hpp"
#include "ess/world/scene.hpp"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <stdexcept>

namespace ess::bench {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// This thread's CPU time (a reader's cost where the machine is shared: the wall clock also
// counts the time the process waited for a core).
double cpuNow() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double g_cpu = 0;  // the best CPU time of the last best()

// The best wall time of `n` runs of f() (the file is in the page cache after the first); g_cpu:
// the best CPU time.
template <class F>
double best(int n, F&& f) {
  double b = 1e30;
  g_cpu = 1e30;
  for (int k = 0; k < n; ++k) {
    const auto t = Clock::now();
    const double c = cpuNow();
    f();
    b = std::min(b, since(t));
    g_cpu = std::min(g_cpu, cpuNow() - c);
  }
  return b;
}
}  // namespace

Json benchScanIo(const std::string& source_dir, const std::string& scratch_dir) {
  namespace fs = std::filesystem;
  const auto files = io::loadWorld(source_dir + "/datasets/worlds/factory");
  const auto scene = world::buildScene(files.hall, files.layout, files.templates, files.layout_path);
  const sim::MeshScene mesh = sim::MeshScene::fromScene(scene);
  const std::string dir = scratch_dir + "/scan_io";
  fs::create_directories(dir);
  Json j = Json::object();
  for (const double res : {0.1, 0.05}) {
    sim::SensorsConfig cfg;  // the [scanner.terrestrial] defaults
    cfg.terrestrial.h_res_deg = cfg.terrestrial.v_res_deg = res;
    const sim::ScanSpec spec = sim::terrestrialSpec(cfg);
    const Eigen::Isometry3d pose = spec.sensorPose(files.hall.start_xy.x(), files.hall.start_xy.y(), 0.3);
    const auto t_sim = Clock::now();
    const sim::SimulatedScan s = sim::simulateScan(mesh, spec, pose, 7);
    const double sim_s = since(t_sim);
    nodes::AcquiredScan a = nodes::toAcquiredScan(s, spec);
    a.scan.pose = pose;
    const std::string tag = res == 0.1 ? "0p1deg" : "0p05deg";
    const std::string pcd = dir + "/scan_" + tag + ".pcd", truth = io::truthPathOf(pcd);
    const auto t_w = Clock::now();
    io::writeScan(pcd, a.scan);
    const double write_s = since(t_w);
    io::writeScanTruth(truth, a.truth);
    j["scan_io.rays_" + tag] = static_cast<unsigned long>(s.num_rays);
    j["scan_io.returns_" + tag] = static_cast<unsigned long>(s.size());
    j["scan_io.simulate_s_" + tag] = sim_s;
    j["scan_io.bytes_per_scan_" + tag] = static_cast<unsigned long>(fs::file_size(pcd));
    j["scan_io.truth_bytes_" + tag] = static_cast<unsigned long>(fs::file_size(truth));
    j["scan_io.write_s_" + tag] = write_s;
    j["scan_io.target_bytes_" + tag] = res == 0.1 ? 40e6 : 150e6;
    // Format 2 of the same scan (x y z intensity, binary_compressed: ESS before the range layout).
    const std::string pcd2 = dir + "/scan_" + tag + "_format2.pcd";
    const auto t_w2 = Clock::now();
    io::legacy::writeScanFormat2(pcd2, a.scan);
    j["scan_io.format2_write_s_" + tag] = since(t_w2);
    j["scan_io.format2_bytes_per_scan_" + tag] = static_cast<unsigned long>(fs::file_size(pcd2));
    if (res == 0.05) {  // the sizes only: the reading times are compared at 0.1 deg
      fs::remove(pcd2);
      fs::remove(pcd);
      fs::remove(truth);
      continue;
    }
    // Each timed call reads (and frees) the scan, no more: counting a grid's returns is a pass over
    // its 65 MB of points that the baseline's size() does not make, so it is done outside.
    std::size_t n = 0;
    j["scan_io.read_s_" + tag] = best(3, [&] { n = io::readScan(pcd).points.size(); });
    j["scan_io.cpu_read_s_" + tag] = g_cpu;
    if (io::readScan(pcd).returns() != s.size()) throw std::logic_error("bench scan_io: the scan read back differs");
    j["scan_io.read_points_s_" + tag] = best(3, [&] { n = io::readScanPoints(pcd).points.size(); });
    j["scan_io.cpu_read_points_s_" + tag] = g_cpu;
    j["scan_io.read_header_s_" + tag] = best(3, [&] { io::readScanHeader(pcd); });
    // Format 2 read by the same readers (old run directories).
    j["scan_io.format2_read_s_" + tag] = best(3, [&] { n = io::readScan(pcd2).points.size(); });
    if (io::readScan(pcd2).returns() != s.size()) throw std::logic_error("bench scan_io: the format-2 scan read back differs");
    j["scan_io.format2_read_points_s_" + tag] = best(3, [&] { n = io::readScanPoints(pcd2).points.size(); });
    fs::remove(pcd2);
    // The baseline: the same returns in the world frame with their labels, binary PLY (ESS before #13).
    const std::string ply = dir + "/scan_" + tag + ".ply";
    const auto t_lw = Clock::now();
    io::legacy::writeScan(ply, s.points_world, s.labels, pose);
    j["scan_io.baseline_write_s_" + tag] = since(t_lw);
    j["scan_io.baseline_bytes_per_scan_" + tag] = static_cast<unsigned long>(fs::file_size(ply));
    j["scan_io.baseline_read_s_" + tag] = best(3, [&] { n = io::legacy::readScan(ply).points_world.size(); });
    j["scan_io.cpu_baseline_read_s_" + tag] = g_cpu;
    j["scan_io.baseline_read_points_s_" + tag] = best(3, [&] { n = io::legacy::readScanPoints(ply).points.size(); });
    j["scan_io.cpu_baseline_read_points_s_" + tag] = g_cpu;
    j["scan_io.read_speed_vs_baseline_" + tag] =
        j["scan_io.baseline_read_points_s_" + tag].get<double>() / j["scan_io.read_points_s_" + tag].get<double>();
    j["scan_io.read_scan_speed_vs_baseline_" + tag] =
        j["scan_io.baseline_read_s_" + tag].get<double>() / j["scan_io.read_s_" + tag].get<double>();
    j["scan_io.target_read_speed_vs_baseline"] = 1.0;  // at least as fast as the reader before #13
    fs::remove(ply);
    fs::remove(pcd);
    fs::remove(truth);
  }
  return j;
}

}  // namespace ess::bench
