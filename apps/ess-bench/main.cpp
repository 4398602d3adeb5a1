// ess-bench: the project's benchmarks. Each runs in a forked child so that its peak memory is its
// own; results are merged into one JSON file (default build/bench/bench.json).
#include "ess/check_job/check_params.hpp"
#include "ess/io/params_file.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/common/cli.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/world_generate.hpp"
#include "bench_offline.hpp"
#include "bench_check.hpp"
#include "bench_faults.hpp"
#include "bench_lcm.hpp"
#include "bench_nav.hpp"
#include "bench_naex.hpp"
#include "bench_mrpt_icp_slam.hpp"
#include "bench_nbs_models.hpp"
#include "bench_pk.hpp"
#include "bench_pk_exact.hpp"
#include "bench_raycast.hpp"
#include "bench_registration.hpp"
#include "bench_scan_io.hpp"
#include "bench_sim.hpp"
#include "bench_slam.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <string>

namespace fs = std::filesystem;

namespace {

const char* kUsage = R"(usage: ess-bench [--only NAME[,NAME...]] [--out FILE] [--source DIR] [--list]

Runs the benchmarks and merges their keys into FILE (default build/bench/bench.json; keys of
benchmarks not run are kept). Every figure is measured in this run; nothing is hard-coded.
  --source DIR   the repository root (default: the current directory)
  --list         print the benchmark names and exit
  --print-params print the effective parameters the benchmarks read (DIR/params/ess.ini with
                 robot.ini, DIR/params/check.ini) and exit

Benchmarks:
  world_factory       generate the default factory at 0.1 m (ess-world generate): seconds, peak RSS
  raycast             project vs OctoMap castRay on the factory: rays/s, ratio, hit agreement
  nbs_step            one NBS decision on the factory after the 15 PK scans of a mission
  pk_factory          the PK phase on the factory with params/ess.ini: runtime, peak RSS
  pk_factory_exact    the PK phase on the factory with the exact voxel-to-SP visibility (all cores), beside
                      the reference implementation on a sample of candidates: seconds, same sets
  pk_factory_octomap  the same PK run with OctoMap castRay as the ray caster (slow)
  lidar_integrate     OS0-128 scans into the NBS dynamic model vs OctoMap insertPointCloud: ms/scan
  static_estimate     approximated static model update for 3 SPs on the factory: seconds per SP
  planner_state       the planner's state file on the factory grid (issue #16): bytes, save/write/restore ms, vs a sweep's integration
  terrestrial_scan    one 0.1-deg terrestrial scan on the factory mesh (Embree, 1 core) vs OctoMap castRay
  lidar_render        OS0-128 scans (2048 x 128) per second on the factory mesh (Embree, 1 core)
  lcm_throughput      OS0-128 LiDAR-scan messages/s through LCM udpm on loopback without loss (private netns)
  lidar_render_egl    OS0-128 scans/s by EGL depth rendering (CFBORender) on the factory, vs Embree
  slam                the localizer on the factory drive (PK path, 200 m, OS0-128 10 Hz) and the corridor: ms/scan, ATE
  check_factory       the installation check (ess-check) of the 'nine' factory from 25 scans: seconds, density, registration
  check_real          the 'real' factory (re-posed, removed, added; issue #17): the default mission, then the check (slow)
  nav                 a factory-wide path (A* on the kept clearance field vs plain Dijkstra and the previous planner) and MRPT's reactive step (vs its previous setting): ms, lengths
  slam_mrpt           MRPT's icp-slam application beside ess-slam on one simulated drive (the cell world): ms/scan, ATE
  offline_mission     one Sec. 4.2.3 mission (medium factory, seed 1, comb 0, pk15, 30 scans, not saved):
                      seconds and its profile (simulation, integration, static estimate, gain, scoring)
  naex                the Naex-like baseline on the robot beside ESS on the 'nine' factory (issue #15 item 3, Tab. 4.1/4.2 vs 4.7):
                      exploration (params/experiments/naex_nine.ini), its 2 cm map checked; the offline ESS mission,
                      registered and checked: naex.* and ess_nine.* (accuracy, sensitivity, median error; slow)
  slam_mrpt_factory   MRPT's icp-slam on the slam benchmark's factory drive as 2D scans (run with slam): slam.mrpt_icp_slam.*
  faults              the cell-world mission through ess-launch with 10 % of the messages lost and one random kill
                      per 600 (faults.*) and per 60 (faults_stress.*) simulated s, beside it without faults:
                      missions completed, scans lost (ESS_BENCH_FAULT_TRIES tries each, default 5; private netns)
)";

struct Context {
  std::string source_dir, scratch_dir;
};

using Bench = std::function<ess::Json(const Context&)>;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

ess::Json benchWorldFactory(const Context& ctx) {
  const double t0 = now();
  const auto w = ess::io::loadWorld(ctx.source_dir + "/datasets/worlds/factory");
  ess::pipeline::GenerateOptions opt;
  opt.resolution_m = 0.1;
  opt.overwrite = true;
  const auto manifest = ess::pipeline::generateWorld(w, ctx.scratch_dir + "/world_factory", opt);
  const double seconds = now() - t0;
  ess::Json r = ess::Json::object();
  r["world_factory.seconds"] = seconds;
  r["world_factory.peak_rss_mb"] = peakRssMb();
  const auto& c = manifest.at("counts");
  r["world_factory.objects"] = c.at("objects").get<double>();
  r["world_factory.triangles"] = c.at("triangles").get<double>();
  r["world_factory.reference_points"] = c.at("reference_points").get<double>();
  r["world_factory.occupied_voxels"] = c.at("occupied_voxels").get<double>();
  r["world_factory.target_seconds"] = 60.0;
  r["world_factory.target_peak_rss_mb"] = 2048.0;
  std::error_code ec;
  fs::remove_all(ctx.scratch_dir + "/world_factory", ec);
  return r;
}

const std::map<std::string, Bench>& registry() {
  static const std::map<std::string, Bench> r = {
      {"world_factory", benchWorldFactory},
      {"raycast", [](const Context& c) { return ess::bench::benchRaycast(c.source_dir); }},
      {"nbs_step", [](const Context& c) { return ess::bench::benchNbsStep(c.source_dir, c.scratch_dir); }},
      {"pk_factory", [](const Context& c) { return ess::bench::benchPkFactory(c.source_dir); }},
      {"pk_factory_exact", [](const Context& c) { return ess::bench::benchPkFactoryExact(c.source_dir); }},
      {"pk_factory_octomap", [](const Context& c) { return ess::bench::benchPkFactoryOctomap(c.source_dir); }},
      {"lidar_integrate", [](const Context& c) { return ess::bench::benchLidarIntegrate(c.source_dir); }},
      {"static_estimate", [](const Context& c) { return ess::bench::benchStaticEstimate(c.source_dir); }},
      {"planner_state", [](const Context& c) { return ess::bench::benchPlannerState(c.source_dir, c.scratch_dir); }},
      {"terrestrial_scan", [](const Context& c) { return ess::bench::benchTerrestrialScan(c.source_dir); }},
      {"lidar_render", [](const Context& c) { return ess::bench::benchLidarScan(c.source_dir); }},
      {"check_factory", [](const Context& c) { return ess::bench::benchCheckFactory(c.source_dir, c.scratch_dir); }},
      {"registration", [](const Context& c) { return ess::bench::benchRegistration(c.source_dir, c.scratch_dir); }},
      {"scan_io", [](const Context& c) { return ess::bench::benchScanIo(c.source_dir, c.scratch_dir); }},
      {"check_real", [](const Context& c) { return ess::bench::benchCheckReal(c.source_dir, c.scratch_dir); }},
      {"lcm_throughput", [](const Context& c) { return ess::bench::benchLcmThroughput(c.source_dir); }},
      {"lidar_render_egl", [](const Context& c) { return ess::bench::benchLidarRenderEgl(c.source_dir); }},
      {"slam", [](const Context& c) { return ess::bench::benchSlam(c.source_dir); }},
      {"nav", [](const Context& c) { return ess::bench::benchNav(c.source_dir); }},
      {"naex", [](const Context& c) { return ess::bench::benchNaex(c.source_dir, c.scratch_dir); }},
      {"slam_mrpt", [](const Context& c) { return ess::bench::benchSlamMrpt(c.source_dir, c.scratch_dir); }},
      {"offline_mission", [](const Context& c) { return ess::bench::benchOfflineMission(c.source_dir, c.scratch_dir); }},
      {"slam_mrpt_factory", [](const Context& c) { return ess::bench::benchSlamMrptFactory(c.source_dir, c.scratch_dir); }},
      {"faults", [](const Context& c) { return ess::bench::benchFaults(c.source_dir, c.scratch_dir); }},
  };
  return r;
}

// Runs `b` in a child process; its JSON comes back through a pipe.
ess::Json runIsolated(const std::string& name, const Bench& b, const Context& ctx) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  // Nothing buffered goes with the child (it would print it again at its freopen or exit).
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fds[0]);
    std::string out;
    int code = 0;
    try {
      out = b(ctx).dump(-1);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ess-bench: %s failed: %s\n", name.c_str(), e.what());
      code = 1;
    }
    std::size_t done = 0;
    while (done < out.size()) {
      const ssize_t w = write(fds[1], out.data() + done, out.size() - done);
      if (w <= 0) break;
      done += static_cast<std::size_t>(w);
    }
    close(fds[1]);
    _exit(code);
  }
  close(fds[1]);
  std::string text;
  char buf[4096];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("benchmark " + name + " failed");
  return ess::Json::parse(text);
}

}  // namespace

int main(int argc, char** argv) {
  ess::io::useHugePageMalloc(argv);
  try {
    ess::Args a(argc, argv, 1, {"help", "list", "print-params"}, {"only", "out", "source"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    if (a.flag("print-params")) {
      const std::string src = a.get("source", ".");
      std::cout << "# " << src << "/params/ess.ini\n" << ess::io::printParams<ess::pipeline::EssParams>(src + "/params/ess.ini")
                << "\n# " << src << "/params/check.ini\n"
                << ess::io::printParams<ess::checkjob::CheckParams>(src + "/params/check.ini");
      return 0;
    }
    if (a.flag("list")) { for (const auto& [k, v] : registry()) std::cout << k << "\n"; return 0; }
    Context ctx;
    ctx.source_dir = a.get("source", ".");
    const std::string out = a.get("out", "build/bench/bench.json");
    fs::create_directories(fs::path(out).parent_path().empty() ? "." : fs::path(out).parent_path());
    ctx.scratch_dir = (fs::path(out).parent_path() / "scratch").string();
    fs::create_directories(ctx.scratch_dir);
    std::vector<std::string> names;
    if (a.has("only")) {
      std::string s = a.get("only", "");
      for (std::size_t p = 0; p <= s.size();) {
        const auto q = s.find(',', p);
        names.push_back(s.substr(p, q == std::string::npos ? std::string::npos : q - p));
        if (q == std::string::npos) break;
        p = q + 1;
      }
    } else {
      for (const auto& [k, v] : registry()) names.push_back(k);
    }
    ess::Json merged = ess::Json::object();
    if (fs::exists(out)) {
      try { merged = ess::Json::parse(ess::io::readFile(out)); } catch (...) { merged = ess::Json::object(); }
    }
    for (const auto& name : names) {
      const auto it = registry().find(name);
      if (it == registry().end()) throw ess::UsageError("unknown benchmark '" + name + "' (see --list)");
      std::fprintf(stderr, "ess-bench: running %s ...\n", name.c_str());
      const ess::Json r = runIsolated(name, it->second, ctx);
      for (const auto& [k, v] : r.items()) {
        merged[k] = v;
        std::printf("  %-40s %s\n", k.c_str(), v.dump(-1).c_str());
      }
    }
    // Ratios of figures measured in this file (the same machine, the latest runs).
    if (ess::jsonFind(merged, "pk_factory.runtime_s") && ess::jsonFind(merged, "pk_factory_octomap.runtime_s"))
      merged["pk_factory.speedup_vs_octomap"] =
          ess::jsonNumber(merged, "pk_factory_octomap.runtime_s") / ess::jsonNumber(merged, "pk_factory.runtime_s");
    ess::io::writeFileAtomic(out, merged.dump(2) + "\n");
    std::printf("wrote %s\n", out.c_str());
    return 0;
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-bench: error: %s\n", e.what());
    return 1;
  }
}
