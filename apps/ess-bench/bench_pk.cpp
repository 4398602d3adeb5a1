#include "bench_pk.hpp"

#include "ess/io/world_io.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pk_plan.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ess/raycast/ray_caster.hpp"

#include <octomap/OcTree.h>
#include <sys/resource.h>

#include <chrono>

namespace ess::bench {
namespace {

double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

Json run(const std::string& source_dir, bool octomap) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto params = pipeline::readPlanParams(source_dir + "/params/ess.ini");
  const auto prior = pipeline::loadPrior(source_dir + "/datasets/worlds/factory", params.resolution_m);
  pk::PkConfig cfg = params.pk;
  cfg.start_xy = prior.start_xy;
  std::unique_ptr<octomap::OcTree> tree;
  std::unique_ptr<raycast::OctomapRayCaster> caster;
  if (octomap) {
    tree = raycast::toOctree(*prior.grid);
    caster = std::make_unique<raycast::OctomapRayCaster>(*tree, prior.grid->geometry());
  }
  const auto t1 = std::chrono::steady_clock::now();
  const auto r = pk::runPkPhase(*prior.grid, cfg, {}, caster.get());
  const auto t2 = std::chrono::steady_clock::now();
  const std::string k = octomap ? "pk_factory_octomap." : "pk_factory.";
  Json j = Json::object();
  j[k + "runtime_s"] = std::chrono::duration<double>(t2 - t1).count();
  j[k + "total_with_loading_s"] = std::chrono::duration<double>(t2 - t0).count();
  j[k + "peak_rss_mb"] = peakRssMb();
  j[k + "status"] = pk::toString(r.status);
  j[k + "num_candidates"] = static_cast<unsigned long>(r.candidates.size());
  j[k + "num_sps"] = static_cast<unsigned long>(r.sps.size());
  j[k + "predicted_coverage"] = r.predicted_coverage;
  j[k + "path_length_2opt_m"] = r.path_length_2opt_m;
  if (!octomap) {
    j["pk_factory.target_runtime_s"] = 60.0;
    j["pk_factory.target_peak_rss_mb"] = 2048.0;
  }
  return j;
}

}  // namespace

Json benchNbsStep(const std::string& source_dir, const std::string& scratch) {
  const std::string truth = scratch + "/nbs_step_truth";
  world::DisturbConfig dc;
  dc.preset = world::DisturbPreset::Nine;
  pipeline::disturbWorld(io::loadWorld(source_dir + "/datasets/worlds/factory"), dc, truth, true);
  auto p = pipeline::readOfflineParams(source_dir + "/params/ess.ini");
  p.mission.strategy = pipeline::Strategy::EssWithPk;
  p.mission.pk_sps = 15;
  p.mission.total_scans = 18;  // the 15 PK scans, then three NBS decisions
  p.save_scans = false;
  const auto r = pipeline::runOffline(source_dir + "/datasets/worlds/factory", truth, p, scratch + "/nbs_step_run");
  Json j = Json::object();
  double first = 0, mx = 0, sum = 0;
  int n = 0;
  for (const auto& s : r.scans)
    if (s.phase == "nbs") {
      if (n == 0) first = s.decision_s;
      mx = std::max(mx, s.decision_s);
      sum += s.decision_s;
      ++n;
    }
  j["nbs_step.seconds"] = first;
  j["nbs_step.max_seconds"] = mx;
  j["nbs_step.mean_seconds"] = n ? sum / n : 0.0;
  j["nbs_step.decisions"] = n;
  j["nbs_step.target_seconds"] = 2.0;
  j["nbs_step.peak_rss_mb"] = peakRssMb();
  return j;
}

Json benchPkFactory(const std::string& source_dir) { return run(source_dir, false); }
Json benchPkFactoryOctomap(const std::string& source_dir) { return run(source_dir, true); }

}  // namespace ess::bench
