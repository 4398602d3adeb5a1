#include "bench_registration.hpp"

#include "ess/check/check.hpp"
#include "ess/check/classify.hpp"
#include "ess/check_job/check_params.hpp"
#include "ess/common/rng.hpp"
#include "ess/io/params_file.hpp"
#include "ess/io/world_io.hpp"
#include "ess/register_job/register_job.hpp"
#include "ess/registration/registration.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/disturb.hpp"
#include "ess/world/scene.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }
// CPU seconds of the whole process (both threads): on a shared, loaded machine the wall time
// says little; this says what the work cost.
double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double cpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The 25 SPs (x, y, m) of the demo's offline mission on the 'nine' factory (as bench_check.cpp).
const double kSps[25][2] = {
    {-22.9500, -14.9500}, {-14.1391, -8.1841}, {-14.5224, 0.6938},  {-20.1045, 6.4534},  {-13.8907, 13.5037},
    {-4.9285, 6.1753},    {10.1211, 6.0974},   {1.1110, 11.6474},   {11.8302, 14.3044},  {18.5231, 12.0861},
    {18.3825, 0.6837},    {18.9364, -12.1799}, {14.4768, -7.9069},  {0.4224, -7.2583},   {-4.0213, -13.2956},
    {-9.0330, -15.1227},  {-14.1290, -14.6852}, {-19.4645, -14.3540}, {-19.6233, -7.4619}, {-22.5799, -3.2285},
    {-18.3547, 0.4432},   {-23.1424, 6.3311},  {-22.8336, 12.1677}, {-18.1837, 15.1738}, {-14.2476, 11.1486}};
constexpr int kScans = 25;
constexpr std::size_t kPclPairs = 10;

// The offline pose-error model's defaults (issue #13: x-y 3 cm, yaw 0.5 deg).
struct PoseErrors {
  double xy_m = 0.03, z_m = 0.01, yaw_deg = 0.5, roll_pitch_deg = 0.05;
};

Eigen::Isometry3d disturb(const Eigen::Isometry3d& truth, const PoseErrors& e, Rng& rng) {
  const double d2r = M_PI / 180;
  Eigen::Isometry3d P = truth;
  P.translation() += Eigen::Vector3d(e.xy_m * rng.normal(), e.xy_m * rng.normal(), e.z_m * rng.normal());
  P.linear() = (Eigen::AngleAxisd(e.yaw_deg * d2r * rng.normal(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(e.roll_pitch_deg * d2r * rng.normal(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(e.roll_pitch_deg * d2r * rng.normal(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix() *
               truth.linear();
  return P;
}

double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }
double angleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180 / M_PI; }
double median(std::vector<double> v) { return check::quantile(std::move(v), 0.5); }

struct Sim {
  const sim::MeshScene* mesh;
  sim::ScanSpec spec;
  std::vector<Eigen::Isometry3d> truth;
  // Scan k in the scanner frame (deterministic: the same points on every call).
  std::vector<Eigen::Vector3f> scan(int k) const {
    const auto s = sim::simulateScan(*mesh, spec, truth[static_cast<std::size_t>(k)], 1000003ULL + 2 * (k + 1) + 1);
    const Eigen::Isometry3f inv = truth[static_cast<std::size_t>(k)].inverse().cast<float>();
    std::vector<Eigen::Vector3f> out(s.points_world.size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = inv * s.points_world[i];
    return out;
  }
};

// Runs fn(k) for k in [0, n) on two threads.
template <class Fn>
void twoThreads(int n, Fn&& fn) {
  std::vector<std::thread> pool;
  for (int t = 0; t < 2; ++t)
    pool.emplace_back([&, t] {
      for (int k = t; k < n; k += 2) fn(k);
    });
  for (auto& t : pool) t.join();
}

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Cloud::Ptr toPcl(const std::vector<Eigen::Vector3f>& pts) {
  Cloud::Ptr c(new Cloud);
  c->reserve(pts.size());
  for (const auto& p : pts) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return c;
}

// PCL's ICP and GICP beside the project's link registration, on the same pairs and clouds.
void pclBaselines(const std::vector<std::unique_ptr<registration::PreparedScan>>& scans,
                  const registration::RegistrationResult& R, const std::vector<Eigen::Isometry3d>& truth,
                  const registration::RegistrationConfig& cfg, Json& j) {
  const std::size_t level = 1;  // 5 cm
  std::vector<const registration::Link*> links;
  for (const auto& l : R.links)
    if (links.size() < kPclPairs) links.push_back(&l);
  double ours_s = 0, icp_s = 0, gicp_s = 0;
  std::vector<double> e_ours, e_icp, e_gicp;
  auto err = [&](const Eigen::Isometry3d& rel, const registration::Link& l) {
    const Eigen::Isometry3d t = truth[l.from].inverse() * truth[l.to];
    return (rel.translation() - t.translation()).norm() * 1000;
  };
  for (const auto* l : links) {
    const auto& from = *scans[l->from];
    const auto& to = *scans[l->to];
    auto t0 = Clock::now();
    const auto mine = registration::registerPair(from, to, l->from, l->to, cfg);
    ours_s += seconds(t0, Clock::now());
    e_ours.push_back(err(mine.relative, *l));
    std::vector<Eigen::Vector3f> src;
    for (auto i : to.sample(level)) src.push_back(to.points(level)[i]);
    const auto source = toPcl(src), target = toPcl(from.points(level));
    const Eigen::Matrix4f guess = l->initial.matrix().cast<float>();
    {
      Cloud aligned;
      t0 = Clock::now();
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
      icp.setInputSource(source);
      icp.setInputTarget(target);
      icp.setMaxCorrespondenceDistance(0.2);
      icp.setMaximumIterations(cfg.icp_max_iterations * static_cast<int>(cfg.voxel_levels_m.size()));
      icp.setTransformationEpsilon(1e-10);
      icp.align(aligned, guess);
      icp_s += seconds(t0, Clock::now());
      e_icp.push_back(err(Eigen::Isometry3d(icp.getFinalTransformation().cast<double>()), *l));
    }
    {
      Cloud aligned;
      t0 = Clock::now();
      pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
      gicp.setInputSource(source);
      gicp.setInputTarget(target);
      gicp.setMaxCorrespondenceDistance(0.2);
      gicp.setMaximumIterations(cfg.icp_max_iterations * static_cast<int>(cfg.voxel_levels_m.size()));
      gicp.setTransformationEpsilon(1e-10);
      gicp.align(aligned, guess);
      gicp_s += seconds(t0, Clock::now());
      e_gicp.push_back(err(Eigen::Isometry3d(gicp.getFinalTransformation().cast<double>()), *l));
    }
  }
  j["registration.pcl_pairs"] = static_cast<unsigned long>(links.size());
  j["registration.project_link_s"] = ours_s;
  j["registration.pcl_icp_s"] = icp_s;
  j["registration.pcl_gicp_s"] = gicp_s;
  j["registration.speedup_vs_pcl_icp"] = ours_s > 0 ? icp_s / ours_s : 0.0;
  j["registration.speedup_vs_pcl_gicp"] = ours_s > 0 ? gicp_s / ours_s : 0.0;
  j["registration.project_link_error_mm_median"] = median(e_ours);
  j["registration.pcl_icp_link_error_mm_median"] = median(e_icp);
  j["registration.pcl_gicp_link_error_mm_median"] = median(e_gicp);
}

// The check of the merged scans at `poses` (scans with use[k] false left out).
void checkAt(const std::string& prefix, const Sim& sim, const std::vector<Eigen::Isometry3d>& poses,
             const std::vector<bool>& use, const world::Scene& prior, const checkjob::CheckParams& params,
             const std::map<std::string, check::TruthOffset>& truth, Json& j) {
  check::MeasuredCloudBuilder builder(prior, params.check);
  std::mutex m;
  twoThreads(kScans, [&](int k) {
    if (!use[static_cast<std::size_t>(k)]) return;
    const auto pts = sim.scan(k);
    const Eigen::Isometry3d& P = poses[static_cast<std::size_t>(k)];
    std::vector<Eigen::Vector3f> kept;
    for (const auto& p : pts) {
      const Eigen::Vector3f w = (P * p.cast<double>()).cast<float>();
      if (builder.keeps(w)) kept.push_back(w);
    }
    std::lock_guard<std::mutex> l(m);
    builder.addKept(kept, pts.size());
  });
  const auto objs = check::registerObjects(prior, builder.build(), params.check);
  const auto c = check::classify(objs, truth, 0.02, params.report_border_m);
  int ned = 0;
  for (const auto& o : objs) ned += o.status != check::ObjectStatus::Ok;
  j[prefix + ".accuracy@0.02"] = c.matrix.accuracy();
  j[prefix + ".sensitivity@0.02"] = c.matrix.sensitivity();
  j[prefix + ".median_xy_error_m"] = median(check::xyErrors(objs, truth));
  j[prefix + ".not_enough_data"] = ned;
  j[prefix + ".scans"] = static_cast<int>(std::count(use.begin(), use.end(), true));
}

}  // namespace

Json benchRegistration(const std::string& source_dir, const std::string&) {
  const auto t_setup = Clock::now();
  const std::string prior_dir = source_dir + "/datasets/worlds/factory";
  const auto w = io::loadWorld(prior_dir);
  const world::Scene prior = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  world::DisturbConfig dc;
  dc.preset = world::DisturbPreset::Nine;
  dc.seed = 1;
  const auto d = world::disturbLayout(prior, w.layout, dc);
  const world::Scene truth_scene = world::buildScene(w.hall, d.layout, w.templates, w.layout_path);
  std::map<std::string, check::TruthOffset> truth;
  for (const auto& o : d.deviations) truth[o.name] = check::TruthOffset{o.dx_m, o.dy_m, o.dz_m, o.dyaw_rad, o.shifted};
  const auto mesh = sim::MeshScene::fromScene(truth_scene);
  Sim sim{&mesh, sim::angComb(0, 1.0).terrestrial, {}};
  sim.spec.effects = sim::ScanEffects::terrestrialBlk360();  // [scanner.terrestrial]'s: pointing error, losses, mixed pixels
  Rng rng(20261213);
  std::vector<Eigen::Isometry3d> estimated;
  for (int k = 0; k < kScans; ++k) {
    sim.truth.push_back(sim.spec.sensorPose(kSps[k][0], kSps[k][1]));
    estimated.push_back(disturb(sim.truth.back(), PoseErrors{}, rng));
  }
  const auto params = io::readParams<regjob::RegisterParams>(source_dir + "/params/register.ini");
  const auto& cfg = params.registration;

  // Simulation (setup) and preparation (timed: what ess-register does after reading a file).
  std::vector<std::unique_ptr<registration::PreparedScan>> prepared(kScans);
  std::vector<double> prep_s(kScans, 0), prep_cpu_s(kScans, 0);
  std::size_t points = 0;
  std::mutex m;
  twoThreads(kScans, [&](int k) {
    const auto pts = sim.scan(k);
    const auto t0 = Clock::now();
    const double c0 = threadCpuSeconds();
    auto p = std::make_unique<registration::PreparedScan>("scan_" + std::to_string(k + 1), pts,
                                                           estimated[static_cast<std::size_t>(k)], cfg, cfg.seed + k);
    const double s = seconds(t0, Clock::now()), c = threadCpuSeconds() - c0;
    std::lock_guard<std::mutex> l(m);
    prep_s[static_cast<std::size_t>(k)] = s;
    prep_cpu_s[static_cast<std::size_t>(k)] = c;
    points += pts.size();
    prepared[static_cast<std::size_t>(k)] = std::move(p);
  });
  double prepare_s = 0;
  for (double s : prep_s) prepare_s += s;
  prepare_s /= 2;  // two threads
  const auto t_reg = Clock::now();
  const double cpu0 = cpuSeconds();
  const auto shell = registration::HallShell::fromScene(prior, cfg);
  std::vector<const registration::PreparedScan*> ptrs;
  for (const auto& p : prepared) ptrs.push_back(p.get());
  const auto R = registration::registerScans(ptrs, shell, cfg);
  const double register_s = seconds(t_reg, Clock::now());
  const double register_cpu_s = cpuSeconds() - cpu0;

  Json j = Json::object();
  j["registration.seconds"] = prepare_s + register_s;
  j["registration.target_seconds"] = 60.0;
  j["registration.prepare_s"] = prepare_s;
  j["registration.register_s"] = register_s;
  j["registration.register_cpu_s"] = register_cpu_s;
  double prepare_cpu_s = 0;
  for (double c : prep_cpu_s) prepare_cpu_s += c;
  j["registration.prepare_cpu_s"] = prepare_cpu_s;
  j["registration.cpu_s"] = prepare_cpu_s + register_cpu_s;
  j["registration.scans"] = kScans;
  j["registration.points"] = static_cast<unsigned long>(points);
  j["registration.registered"] = static_cast<unsigned long>(R.registered());
  j["registration.links"] = static_cast<unsigned long>(R.links.size());
  int ok = 0, weak = 0, failed = 0, degenerate = 0;
  for (const auto& l : R.links) {
    ok += l.status == registration::LinkStatus::Ok;
    weak += l.status == registration::LinkStatus::Weak;
    failed += l.status == registration::LinkStatus::Failed;
    degenerate += l.status == registration::LinkStatus::Degenerate;
  }
  j["registration.links_ok"] = ok;
  j["registration.links_weak"] = weak;
  j["registration.links_failed"] = failed;
  j["registration.links_degenerate"] = degenerate;
  std::vector<double> err_mm, before_mm;
  double yaw_max = 0, ang_max = 0;
  for (int k = 0; k < kScans; ++k) {
    const auto& s = R.scans[static_cast<std::size_t>(k)];
    const auto& T = sim.truth[static_cast<std::size_t>(k)];
    before_mm.push_back((estimated[static_cast<std::size_t>(k)].translation() - T.translation()).norm() * 1000);
    if (s.status != registration::ScanStatus::Registered) continue;
    err_mm.push_back((s.pose.translation() - T.translation()).norm() * 1000);
    const Eigen::Matrix3d E = s.pose.rotation() * T.rotation().transpose();
    yaw_max = std::max(yaw_max, std::abs(yawOf(E)) * 180 / M_PI);
    ang_max = std::max(ang_max, angleDeg(E));
  }
  j["registration.pose_error_mm_median"] = median(err_mm);
  j["registration.pose_error_mm_max"] = err_mm.empty() ? 0.0 : *std::max_element(err_mm.begin(), err_mm.end());
  j["registration.target_pose_error_mm_median"] = 2.0;
  j["registration.target_pose_error_mm_max"] = 5.0;
  j["registration.yaw_error_deg_max"] = yaw_max;
  j["registration.target_yaw_error_deg_max"] = 0.01;
  j["registration.angle_error_deg_max"] = ang_max;
  j["registration.estimated_pose_error_mm_median"] = median(before_mm);
  j["registration.anchor_inliers"] = static_cast<unsigned long>(R.anchor.inliers);
  j["registration.setup_s"] = seconds(t_setup, t_reg) - prepare_s;
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  j["registration.peak_rss_mb"] = static_cast<double>(u.ru_maxrss) / 1024.0;

  pclBaselines(prepared, R, sim.truth, cfg, j);
  prepared.clear();

  // The installation check on the registered poses (failed scans left out) and on the estimated ones.
  const auto cparams = checkjob::readCheckParams(source_dir + "/params/check.ini");
  std::vector<Eigen::Isometry3d> reg_poses;
  std::vector<bool> use_reg, use_all(kScans, true);
  for (const auto& s : R.scans) {
    reg_poses.push_back(s.pose);
    use_reg.push_back(s.status == registration::ScanStatus::Registered);
  }
  checkAt("check_registered", sim, reg_poses, use_reg, prior, cparams, truth, j);
  checkAt("check_unregistered", sim, estimated, use_all, prior, cparams, truth, j);
  return j;
}

}  // namespace ess::bench
