#include "bench_check.hpp"

#include "ess/register_job/register_job.hpp"
#include "ess/check_job/check_job.hpp"
#include "ess/check_job/check_report.hpp"
#include "ess/check/classify.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/disturb.hpp"
#include "ess/world/scene.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

namespace fs = std::filesystem;

namespace ess::bench {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// The 25 SPs (x, y, m) of the demo's offline mission on the 'nine' factory (15 PK SPs + 10 NBS).
const double kSps[25][2] = {
    {-22.9500, -14.9500}, {-14.1391, -8.1841}, {-14.5224, 0.6938},  {-20.1045, 6.4534},  {-13.8907, 13.5037},
    {-4.9285, 6.1753},    {10.1211, 6.0974},   {1.1110, 11.6474},   {11.8302, 14.3044},  {18.5231, 12.0861},
    {18.3825, 0.6837},    {18.9364, -12.1799}, {14.4768, -7.9069},  {0.4224, -7.2583},   {-4.0213, -13.2956},
    {-9.0330, -15.1227},  {-14.1290, -14.6852}, {-19.4645, -14.3540}, {-19.6233, -7.4619}, {-22.5799, -3.2285},
    {-18.3547, 0.4432},   {-23.1424, 6.3311},  {-22.8336, 12.1677}, {-18.1837, 15.1738}, {-14.2476, 11.1486}};

// The PCL ICP baseline (project rule: speeds as ratios against PCL ICP measured in the same run).
// A fixed subset: the first kPclObjects objects by name that the check judged (status Ok). For
// each, the project's first ICP run (check::firstIcpInputs: the object's reference cloud and its
// prepared crop of the measured cloud, from the prior pose) and PCL's ICP on exactly the same
// points from the same start: pcl::IterativeClosestPoint (point-to-point, SVD) and
// pcl::IterativeClosestPointWithNormals (point-to-plane, the reference cloud's face normals).
// Both single-threaded, one object after another; each time includes building the
// nearest-neighbour index of the reference cloud (the project's SurfaceModel, PCL's
// search::KdTree, handed to PCL's ICP ready built; *_index_s) but not copying the points into
// PCL's cloud type. The project's time also holds its final fitness evaluation. PCL runs with the project's limits: pairing
// distance icp_max_correspondence_m, icp_max_iterations, translation epsilon icp_convergence_m.
constexpr std::size_t kPclObjects = 40;

struct Offsets {
  double dx = 0, dy = 0;
};

Offsets offsetsOf(const Eigen::Isometry3d& measured_to_model, const world::PlacedObject& o) {
  check::ObjectResult r;
  check::offsetsFromMotion(measured_to_model.inverse(), o.pose.translation(), r);
  return {r.dx_m, r.dy_m};
}

double median(std::vector<double> v) { return check::quantile(std::move(v), 0.5); }

// PCL's ICP classes with their iteration count (a protected member) readable.
template <class Base>
struct Counted : Base {
  int iterations() const { return this->nr_iterations_; }
  bool hitMaxIterations() const {
    return this->convergence_criteria_->getConvergenceState() ==
           pcl::registration::DefaultConvergenceCriteria<float>::CONVERGENCE_CRITERIA_ITERATIONS;
  }
};

void pclBaseline(const world::Scene& prior, const checkjob::CheckJobResult& r, const check::CheckConfig& cfg,
                 const std::map<std::string, check::TruthOffset>& truth, Json& j) {
  std::vector<std::pair<std::string, std::size_t>> ok;
  for (std::size_t i = 0; i < r.objects.size(); ++i)
    if (r.objects[i].status == check::ObjectStatus::Ok && truth.count(r.objects[i].name)) ok.emplace_back(r.objects[i].name, i);
  std::sort(ok.begin(), ok.end());
  if (ok.size() > kPclObjects) ok.resize(kPclObjects);
  std::vector<std::size_t> idx;
  for (const auto& [name, i] : ok) idx.push_back(i);
  const auto inputs = check::firstIcpInputs(prior, *r.measured, cfg, idx);

  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  using CloudN = pcl::PointCloud<pcl::PointNormal>;
  double project_s = 0, pcl_s = 0, pcln_s = 0;                    // index + ICP
  double project_index_s = 0, pcl_index_s = 0, pcln_index_s = 0;  // of which the index
  std::vector<double> err_project, err_pcl, err_pcln, err_job, diff, diffn;
  std::size_t points = 0, pcl_at_max = 0, pcln_at_max = 0;
  long project_it = 0, pcl_it = 0, pcln_it = 0;
  for (const auto& in : inputs) {
    const auto& o = prior.objects[in.object];
    const auto& t = truth.at(o.name);
    points += in.points.size();
    // Inputs in PCL's types, outside the timed part.
    Cloud::Ptr src(new Cloud), tgt(new Cloud);
    CloudN::Ptr srcn(new CloudN), tgtn(new CloudN);
    for (const auto& p : in.points) {
      src->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      pcl::PointNormal q;
      q.x = p.x(), q.y = p.y(), q.z = p.z();
      q.normal_x = q.normal_y = q.normal_z = 0.f;
      srcn->push_back(q);
    }
    for (std::size_t k = 0; k < in.model.points.size(); ++k) {
      const auto& p = in.model.points[k];
      const auto& n = in.model.normals[k];
      tgt->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      pcl::PointNormal q;
      q.x = p.x(), q.y = p.y(), q.z = p.z();
      q.normal_x = n.x(), q.normal_y = n.y(), q.normal_z = n.z();
      tgtn->push_back(q);
    }
    check::SurfaceSamples samples = in.model;

    // The project: its index over the reference cloud, then its ICP from the prior pose.
    auto t0 = Clock::now();
    const check::SurfaceModel model(std::move(samples));
    project_index_s += seconds(t0, Clock::now());
    const check::IcpResult mine = model.icp(in.points, Eigen::Isometry3d::Identity(), cfg);
    project_s += seconds(t0, Clock::now());
    project_it += mine.iterations;

    // PCL point-to-point.
    Cloud aligned;
    t0 = Clock::now();
    Counted<pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>> icp;
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(tgt);
    pcl_index_s += seconds(t0, Clock::now());
    icp.setInputSource(src);
    icp.setInputTarget(tgt);
    icp.setSearchMethodTarget(tree, true);
    icp.setMaxCorrespondenceDistance(cfg.icp_max_correspondence_m);
    icp.setMaximumIterations(cfg.icp_max_iterations);
    icp.setTransformationEpsilon(cfg.icp_convergence_m * cfg.icp_convergence_m);
    icp.align(aligned, Eigen::Matrix4f::Identity());
    pcl_s += seconds(t0, Clock::now());
    pcl_it += icp.iterations();
    pcl_at_max += icp.hitMaxIterations();
    Eigen::Isometry3d T_pcl(icp.getFinalTransformation().cast<double>());

    // PCL point-to-plane.
    CloudN alignedn;
    t0 = Clock::now();
    Counted<pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal>> icpn;
    pcl::search::KdTree<pcl::PointNormal>::Ptr treen(new pcl::search::KdTree<pcl::PointNormal>);
    treen->setInputCloud(tgtn);
    pcln_index_s += seconds(t0, Clock::now());
    icpn.setInputSource(srcn);
    icpn.setInputTarget(tgtn);
    icpn.setSearchMethodTarget(treen, true);
    icpn.setMaxCorrespondenceDistance(cfg.icp_max_correspondence_m);
    icpn.setMaximumIterations(cfg.icp_max_iterations);
    icpn.setTransformationEpsilon(cfg.icp_convergence_m * cfg.icp_convergence_m);
    icpn.align(alignedn, Eigen::Matrix4f::Identity());
    pcln_s += seconds(t0, Clock::now());
    pcln_it += icpn.iterations();
    pcln_at_max += icpn.hitMaxIterations();
    Eigen::Isometry3d T_pcln(icpn.getFinalTransformation().cast<double>());

    const Offsets a = offsetsOf(mine.measured_to_model, o), b = offsetsOf(T_pcl, o), c = offsetsOf(T_pcln, o);
    err_project.push_back(std::hypot(a.dx - t.dx_m, a.dy - t.dy_m));
    err_pcl.push_back(std::hypot(b.dx - t.dx_m, b.dy - t.dy_m));
    err_pcln.push_back(std::hypot(c.dx - t.dx_m, c.dy - t.dy_m));
    diff.push_back(std::hypot(a.dx - b.dx, a.dy - b.dy));
    diffn.push_back(std::hypot(a.dx - c.dx, a.dy - c.dy));
    const auto& full = r.objects[in.object];
    err_job.push_back(std::hypot(full.dx_m - t.dx_m, full.dy_m - t.dy_m));
  }
  j["check_factory.pcl_icp_objects"] = static_cast<unsigned long>(inputs.size());
  j["check_factory.pcl_icp_points"] = static_cast<unsigned long>(points);
  j["check_factory.project_icp_s"] = project_s;
  j["check_factory.pcl_icp_s"] = pcl_s;
  j["check_factory.pcl_icp_point_to_plane_s"] = pcln_s;
  j["check_factory.icp_speedup_vs_pcl"] = project_s > 0 ? pcl_s / project_s : 0.0;
  j["check_factory.icp_speedup_vs_pcl_point_to_plane"] = project_s > 0 ? pcln_s / project_s : 0.0;
  j["check_factory.project_icp_index_s"] = project_index_s;
  j["check_factory.pcl_icp_index_s"] = pcl_index_s;
  j["check_factory.pcl_icp_point_to_plane_index_s"] = pcln_index_s;
  const double project_align_s = project_s - project_index_s;
  j["check_factory.icp_align_speedup_vs_pcl"] = project_align_s > 0 ? (pcl_s - pcl_index_s) / project_align_s : 0.0;
  j["check_factory.icp_align_speedup_vs_pcl_point_to_plane"] =
      project_align_s > 0 ? (pcln_s - pcln_index_s) / project_align_s : 0.0;
  const double n = inputs.empty() ? 1.0 : static_cast<double>(inputs.size());
  j["check_factory.project_icp_mean_iterations"] = static_cast<double>(project_it) / n;
  j["check_factory.pcl_icp_mean_iterations"] = static_cast<double>(pcl_it) / n;
  j["check_factory.pcl_icp_point_to_plane_mean_iterations"] = static_cast<double>(pcln_it) / n;
  j["check_factory.pcl_icp_at_max_iterations"] = static_cast<unsigned long>(pcl_at_max);
  j["check_factory.pcl_icp_point_to_plane_at_max_iterations"] = static_cast<unsigned long>(pcln_at_max);
  j["check_factory.icp_median_xy_diff_m"] = median(diff);
  j["check_factory.icp_median_xy_diff_point_to_plane_m"] = median(diffn);
  j["check_factory.project_icp_median_xy_error_m"] = median(err_project);
  j["check_factory.project_icp_p90_xy_error_m"] = check::quantile(err_project, 0.9);
  j["check_factory.pcl_icp_median_xy_error_m"] = median(err_pcl);
  j["check_factory.pcl_icp_p90_xy_error_m"] = check::quantile(err_pcl, 0.9);
  j["check_factory.pcl_icp_point_to_plane_median_xy_error_m"] = median(err_pcln);
  j["check_factory.pcl_icp_point_to_plane_p90_xy_error_m"] = check::quantile(err_pcln, 0.9);
  j["check_factory.pcl_subset_job_median_xy_error_m"] = median(err_job);
}

}  // namespace

Json benchCheckFactory(const std::string& source_dir, const std::string& scratch_dir) {
  const auto t0 = Clock::now();
  const std::string prior_dir = source_dir + "/datasets/worlds/factory";
  const auto w = io::loadWorld(prior_dir);
  const world::Scene prior = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  world::DisturbConfig dc;
  dc.preset = world::DisturbPreset::Nine;
  dc.seed = 1;
  const auto d = world::disturbLayout(prior, w.layout, dc);
  const world::Scene truth = world::buildScene(w.hall, d.layout, w.templates, w.layout_path);
  const std::string dir = scratch_dir + "/check_factory";
  fs::remove_all(dir);
  fs::create_directories(dir + "/run/scans");
  {
    std::ofstream gt(dir + "/ground_truth.csv");
    gt << "name,dx_m,dy_m,dz_m,dyaw_rad,shifted\n";
    char b[256];
    for (const auto& o : d.deviations) {
      std::snprintf(b, sizeof b, "%s,%.6f,%.6f,%.6f,%.6f,%s\n", o.name.c_str(), o.dx_m, o.dy_m, o.dz_m, o.dyaw_rad,
                    o.shifted ? "yes" : "no");
      gt << b;
    }
  }
  const auto mesh = sim::MeshScene::fromScene(truth);
  const auto spec = sim::angComb(0, 1.0).terrestrial;
  std::size_t points = 0;
  std::vector<std::thread> pool;
  std::vector<std::size_t> counts(25, 0);
  for (int t = 0; t < 2; ++t)
    pool.emplace_back([&, t] {
      for (int k = t; k < 25; k += 2) {
        const auto pose = spec.sensorPose(kSps[k][0], kSps[k][1]);
        const auto s = sim::simulateScan(mesh, spec, pose, 1000003ULL + 2 * (k + 1) + 1);
        char name[64];
        std::snprintf(name, sizeof name, "/run/scans/scan_%02d.pcd", k + 1);
        nodes::AcquiredScan a = nodes::toAcquiredScan(s, spec);
        a.scan.pose = pose;  // the exact pose: the check's own figures, without registration
        a.scan.pose_kind = io::PoseKind::GroundTruth;
        io::writeScan(dir + name, a.scan);
        counts[static_cast<std::size_t>(k)] = s.size();
      }
    });
  for (auto& t : pool) t.join();
  for (auto c : counts) points += c;
  const auto t1 = Clock::now();

  checkjob::CheckJobOptions opt;
  opt.run_dirs = {dir + "/run"};
  opt.prior_dir = prior_dir;
  opt.truth = dir + "/ground_truth.csv";
  opt.out_dir = dir + "/report";
  opt.overwrite = true;
  const auto params = checkjob::readCheckParams(source_dir + "/params/check.ini");
  const auto r = checkjob::runCheckJob(opt, params, {}, false);
  const auto t2 = Clock::now();
  const Json summary = checkjob::summaryJson(r);

  Json j = Json::object();
  j["check_factory.seconds"] = seconds(t1, t2);
  j["check_factory.target_seconds"] = 60.0;
  j["check_factory.read_s"] = r.timings.read_s;
  j["check_factory.density_s"] = r.timings.density_s;
  j["check_factory.registration_s"] = r.timings.registration_s;
  j["check_factory.setup_s"] = seconds(t0, t1);
  j["check_factory.scans"] = 25;
  j["check_factory.points"] = static_cast<unsigned long>(points);
  j["check_factory.objects"] = static_cast<unsigned long>(r.objects.size());
  for (const char* k : {"check.accuracy@0.02", "check.sensitivity@0.02", "check.median_xy_error_m", "check.p90_xy_error_m",
                        "check.not_enough_data"})
    if (const Json* v = jsonFind(summary, k)) j[std::string("check_factory.") + (k + 6)] = *v;
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const double peak_rss_mb = static_cast<double>(u.ru_maxrss) / 1024.0;  // before the baseline's own memory
  {
    std::map<std::string, check::TruthOffset> tr;
    for (const auto& o : d.deviations)
      tr[o.name] = check::TruthOffset{o.dx_m, o.dy_m, o.dz_m, o.dyaw_rad, o.shifted, false, false};
    pclBaseline(prior, r, params.check, tr, j);
  }
  j["check_factory.peak_rss_mb"] = peak_rss_mb;
  fs::remove_all(dir);
  return j;
}

Json benchCheckReal(const std::string& source_dir, const std::string& scratch_dir) {
  const std::string prior_dir = source_dir + "/datasets/worlds/factory";
  const std::string dir = scratch_dir + "/check_real";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The 'real' factory (seed 1) and the default mission on it (params/ess.ini), as ess-world
  // disturb and ess-offline write them.
  const auto t0 = Clock::now();
  world::DisturbConfig dc;
  dc.preset = world::DisturbPreset::Real;
  dc.seed = 1;
  pipeline::disturbWorld(io::loadWorld(prior_dir), dc, dir + "/truth", true);
  const auto t0_mission = Clock::now();
  const auto cm = runCheckedOfflineMission(source_dir, prior_dir, dir + "/truth", dir + "/mission", dir + "/report",
                                           checkjob::readCheckParams(source_dir + "/params/check.ini"));
  const auto& r = cm.check;
  const Json summary = checkjob::summaryJson(r);

  Json j = Json::object();
  j["check_real.mission_s"] = seconds(t0, t0_mission) + cm.mission_s;  // the disturbed world and the mission
  j["check_real.registration_job_s"] = cm.registration_s;
  j["check_real.seconds"] = cm.check_s;
  j["check_real.read_s"] = r.timings.read_s;
  j["check_real.density_s"] = r.timings.density_s;
  j["check_real.registration_s"] = r.timings.registration_s;
  j["check_real.evidence_s"] = r.timings.evidence_s;
  j["check_real.scans"] = static_cast<unsigned long>(cm.scans);
  j["check_real.objects"] = static_cast<unsigned long>(r.objects.size());
  for (const char* k : {"check.missing", "check.unexpected", "check.configuration_differs", "check.not_enough_data",
                        "check.accuracy@0.005", "check.accuracy@0.01", "check.accuracy@0.02", "check.accuracy@0.05",
                        "check.sensitivity@0.02", "check.median_xy_error_m", "check.p90_xy_error_m", "check.rays_cast",
                        "check.missing_tp", "check.missing_fp", "check.missing_fn", "check.configuration_tp",
                        "check.configuration_fp", "check.configuration_fn", "check.added_found",
                        "check.added_max_centre_error_m", "check.added_max_size_error_m", "check.unexpected_unmatched"})
    if (const Json* v = jsonFind(summary, k)) j[std::string("check_real.") + (k + 6)] = *v;
  // The targets: every re-posed manipulator's base judged right at 0.02 m, every removed
  // object missing, every added object of at least 0.3 m found, no false "shifted".
  int reposed = 0, bases_right = 0, removed = 0, removed_missing = 0, false_shifted = 0;
  for (const auto& o : r.objects) {
    const check::TruthOffset* t = r.truthOf(o.name);
    if (!t) continue;
    const bool ok = o.status == check::ObjectStatus::Ok;
    if (t->reposed) {
      ++reposed;
      bases_right += ok && check::isShifted(o.dx_m, o.dy_m, 0.02) == check::isShifted(t->dx_m, t->dy_m, 0.02);
    }
    if (t->removed) {
      ++removed;
      removed_missing += o.status == check::ObjectStatus::Missing;
    }
    false_shifted += ok && r.shifted(o) && !check::isShifted(t->dx_m, t->dy_m, 0.02);
  }
  int added_big = 0, added_big_found = 0;
  for (std::size_t k = 0; k < r.truth.added.size() && k < r.added_matches.size(); ++k) {
    const auto& a = r.truth.added[k];
    if (std::max({a.size_x_m, a.size_y_m, a.height_m}) < 0.3) continue;
    ++added_big;
    added_big_found += r.added_matches[k].cluster != 0;
  }
  j["check_real.reposed"] = reposed;
  j["check_real.reposed_bases_right"] = bases_right;
  j["check_real.target_reposed_bases_right"] = reposed;
  j["check_real.removed"] = removed;
  j["check_real.removed_missing"] = removed_missing;
  j["check_real.target_removed_missing"] = removed;
  j["check_real.added_0_3m"] = added_big;
  j["check_real.added_0_3m_found"] = added_big_found;
  j["check_real.target_added_0_3m_found"] = added_big;
  j["check_real.false_shifted"] = false_shifted;
  j["check_real.target_false_shifted"] = 0;
  fs::remove_all(dir);
  return j;
}

CheckedMission runCheckedOfflineMission(const std::string& source_dir, const std::string& prior_dir, const std::string& truth_dir,
                                        const std::string& run_dir, const std::string& check_dir,
                                        const checkjob::CheckParams& check_params) {
  CheckedMission out;
  const auto t0 = Clock::now();
  const auto op = pipeline::readOfflineParams(source_dir + "/params/ess.ini");
  pipeline::prepareOfflineRunDir(run_dir, true);
  out.scans = pipeline::runOffline(prior_dir, truth_dir, op, run_dir).scans.size();
  // The scans carry the robot's estimated poses ([offline] pose_error_*): registered first, as
  // scripts/demo does; the check then reads run_dir/registration/poses.csv.
  const auto t1 = Clock::now();
  regjob::RegisterJobOptions ro;
  ro.run_dir = run_dir;
  ro.prior_dir = prior_dir;
  ro.out_dir = run_dir + "/registration";
  ro.overwrite = true;
  regjob::runRegisterJob(ro, regjob::readRegisterParams(source_dir + "/params/register.ini"), {}, false);
  const auto t2 = Clock::now();
  checkjob::CheckJobOptions co;
  co.run_dirs = {run_dir};
  co.prior_dir = prior_dir;
  co.truth = truth_dir;
  co.out_dir = check_dir;
  co.overwrite = true;
  out.check = checkjob::runCheckJob(co, check_params, {}, false);
  const auto t3 = Clock::now();
  out.mission_s = seconds(t0, t1);
  out.registration_s = seconds(t1, t2);
  out.check_s = seconds(t2, t3);
  return out;
}

}  // namespace ess::bench
