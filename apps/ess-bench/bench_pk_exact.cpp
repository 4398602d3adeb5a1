#include "bench_pk_exact.hpp"

#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pk_plan.hpp"
#include "ess/pk/pk_phase.hpp"
#include "ess/raycast/ray_caster.hpp"

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <thread>

namespace ess::bench {
namespace {

// CPU time of the calling thread (the one-core figures beside their wall time).
double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Json benchPkFactoryExact(const std::string& source_dir) {
  const auto params = pipeline::readPlanParams(source_dir + "/params/ess.ini");
  const auto prior = pipeline::loadPrior(source_dir + "/datasets/worlds/factory", params.resolution_m);
  pk::PkConfig cfg = params.pk;
  cfg.start_xy = prior.start_xy;
  cfg.visibility = pk::VisibilityMode::ThreeDExact;
  const auto& sm = cfg.scanner;
  Json j = Json::object();

  // The whole PK phase with the exact visibility (all cores unless [pk] threads says otherwise).
  // Beside the wall time, the CPU time of the process over it (all threads): on a machine shared
  // with other work the wall time grows, the CPU time much less.
  const auto cpuSeconds = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  const double cpu0 = cpuSeconds();
  auto t0 = std::chrono::steady_clock::now();
  const auto r = pk::runPkPhase(*prior.grid, cfg);
  const double seconds = secondsSince(t0);
  j["pk_factory_exact.seconds"] = seconds;
  j["pk_factory_exact.cpu_seconds"] = cpuSeconds() - cpu0;
  j["pk_factory_exact.target_seconds"] = 60.0;
  j["pk_factory_exact.threads"] = cfg.threads > 0 ? cfg.threads : static_cast<int>(std::thread::hardware_concurrency());
  j["pk_factory_exact.status"] = pk::toString(r.status);
  j["pk_factory_exact.num_candidates"] = static_cast<unsigned long>(r.candidates.size());
  j["pk_factory_exact.num_sps"] = static_cast<unsigned long>(r.sps.size());
  j["pk_factory_exact.predicted_coverage"] = r.predicted_coverage;
  j["pk_factory_exact.universe_voxels"] = static_cast<unsigned long>(r.universe);
  if (r.status != pk::PkStatus::Ok) return j;

  // A sample of candidates, spread over the list (the start included): the reference and the
  // fast implementation, both on one core, and the sets they give.
  const pk::OccupiedIndex index(*prior.grid, cfg.count_z_min_m, cfg.count_z_max_m);
  const raycast::DenseRayCaster dense(*prior.grid);
  const pk::ExactVisibility exact(*prior.grid, index);
  const int samples = 6;
  const std::size_t n = r.candidates.size();
  bool equal = true;
  double ref_s = 0, fast_s = 0, ref_cpu = 0, fast_cpu = 0;
  std::size_t differing = 0;
  pk::ExactVisibilityStats sum;
  for (int k = 0; k < samples; ++k) {
    const std::size_t i = static_cast<std::size_t>(k) * n / static_cast<std::size_t>(samples);
    const Eigen::Vector3d o(r.candidates[i].xy.x(), r.candidates[i].xy.y(), sm.sensor_height_m);
    t0 = std::chrono::steady_clock::now();
    double c0 = threadCpuSeconds();
    const pk::BitSet ref = pk::visibility3DReverse(dense, index, o, sm.min_range_m, sm.max_range_m);
    ref_s += secondsSince(t0);
    ref_cpu += threadCpuSeconds() - c0;
    t0 = std::chrono::steady_clock::now();
    c0 = threadCpuSeconds();
    pk::ExactVisibilityStats st;
    const pk::BitSet fast = exact.visibleFrom(o, sm.min_range_m, sm.max_range_m, &st);
    fast_s += secondsSince(t0);
    fast_cpu += threadCpuSeconds() - c0;
    sum.in_range += st.in_range;
    sum.hidden_faces += st.hidden_faces;
    sum.casts += st.casts;
    sum.proven_blocked += st.proven_blocked;
    sum.visible += st.visible;
    sum.casts_visible += st.casts_visible;
    sum.hidden_cover += st.hidden_cover;
    sum.hidden_cone += st.hidden_cone;
    sum.walk_steps += st.walk_steps;
    sum.exact_casts += st.exact_casts;
    const std::size_t diff = ref.countNotIn(fast) + fast.countNotIn(ref);
    differing += diff;
    if (diff != 0 || ref.words() != r.visibility[i].words()) equal = false;
  }
  j["pk_factory_exact.visible_sets_equal"] = equal;
  j["pk_factory_exact.sample_candidates"] = samples;
  j["pk_factory_exact.sample_differing_voxels"] = static_cast<unsigned long>(differing);
  j["pk_factory_exact.reference_seconds_per_candidate"] = ref_s / samples;
  j["pk_factory_exact.fast_seconds_per_candidate_1core"] = fast_s / samples;
  j["pk_factory_exact.speedup_1core"] = fast_s > 0 ? ref_s / fast_s : 0.0;
  j["pk_factory_exact.reference_cpu_seconds_per_candidate"] = ref_cpu / samples;
  j["pk_factory_exact.fast_cpu_seconds_per_candidate"] = fast_cpu / samples;
  j["pk_factory_exact.reference_projected_all_s"] = ref_s / samples * static_cast<double>(n);
  const double per = 1.0 / samples;
  j["pk_factory_exact.sample_in_range_voxels"] = static_cast<double>(sum.in_range) * per;
  j["pk_factory_exact.sample_hidden_by_faces"] = static_cast<double>(sum.hidden_faces) * per;
  j["pk_factory_exact.sample_hidden_by_cover"] = static_cast<double>(sum.hidden_cover) * per;
  j["pk_factory_exact.sample_hidden_by_cone"] = static_cast<double>(sum.hidden_cone) * per;
  j["pk_factory_exact.sample_walk_steps"] = static_cast<double>(sum.walk_steps) * per;
  j["pk_factory_exact.sample_casts_at_ties"] = static_cast<double>(sum.exact_casts) * per;
  j["pk_factory_exact.sample_casts"] = static_cast<double>(sum.casts) * per;
  j["pk_factory_exact.sample_rays_proven_blocked"] = static_cast<double>(sum.proven_blocked) * per;
  j["pk_factory_exact.sample_casts_for_visible"] = static_cast<double>(sum.casts_visible) * per;
  j["pk_factory_exact.sample_visible"] = static_cast<double>(sum.visible) * per;
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  j["pk_factory_exact.peak_rss_mb"] = static_cast<double>(u.ru_maxrss) / 1024.0;
  return j;
}

}  // namespace ess::bench
