// The check job (Sec. 3.6.2, 4.3): inputs, the measured cloud, density, registration, the
// classification against the ground truth - as a value; check_report.cpp writes it.
#include "ess/check_job/check_job.hpp"
#include "format.hpp"

#include "ess/check_job/check_report.hpp"
#include "ess/common/error.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>

namespace fs = std::filesystem;

namespace ess::checkjob {

const char* toString(DensityModel m) { return m == DensityModel::Truth ? "truth" : "prior"; }

bool CheckJobResult::shifted(const check::ObjectResult& o) const {
  return o.status == check::ObjectStatus::Ok && check::isShifted(o.dx_m, o.dy_m, params.report_threshold_m);
}

const check::TruthOffset* CheckJobResult::truthOf(const std::string& name) const {
  const auto it = truth.offsets.find(name);
  return it == truth.offsets.end() ? nullptr : &it->second;
}

namespace {

using namespace detail;

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
using Log = std::function<void(const std::string&)>;


// The scans of every run, cut to max_scans, with their poses (the main run's from opt.poses_file
// or its registration/poses.csv; the other runs' from their own registration/poses.csv).
std::vector<RunScans> scanLists(const CheckJobOptions& opt) {
  std::vector<RunScans> scans;
  for (std::size_t k = 0; k < opt.run_dirs.size(); ++k) {
    const auto& r = opt.run_dirs[k];
    auto s = listScans(r);
    if (opt.max_scans > 0 && static_cast<int>(s.size()) > opt.max_scans) s.resize(static_cast<std::size_t>(opt.max_scans));
    const bool main = k + 1 == opt.run_dirs.size();
    scans.push_back(resolveRunScans(r, std::move(s), main ? opt.poses_file : std::string(), opt.use_estimated_poses));
  }
  return scans;
}

// Feeds scans into one builder (the estimation's, over the prior) and optionally a second one
// (the density's, over the true layout: Sec. 4.1.2). Each builder keeps only its own region, so
// the estimation's cloud is the same with or without the truth. Files are parsed on two reader
// threads ahead of the accumulating one; labels (the simulator's truth) are never read.
class ScanFeed {
 public:
  ScanFeed(check::MeasuredCloudBuilder& main, check::MeasuredCloudBuilder* density) : main_(main), density_(density) {}
  /// Also the hall-wide evidence (missing and unexpected equipment): every ray_stride-th point of a
  /// scan is a ray from its pose, every unexpected_stride-th point off floor and shell is occupancy.
  void evidence(check::RayEvidence* rays, check::HallOccupancy* occupancy, const check::CheckConfig& c) {
    rays_ = rays;
    occ_ = occupancy;
    ray_stride_ = static_cast<std::size_t>(c.ray_stride);
    occ_stride_ = static_cast<std::size_t>(c.unexpected_stride);
  }

  /// Reads `files` in order; `after(k)` runs after the k-th scan (1-based).
  void run(const std::vector<ScanInput>& files, bool bars, const std::function<void(std::size_t)>& after,
           const Log& say) {
    ProgressBar bar("scans");
    double wait_s = 0, add_s = 0;
    std::vector<std::future<Scan>> ahead(files.size());
    auto launch = [&](std::size_t k) {
      if (k < files.size()) ahead[k] = std::async(std::launch::async, [this, &files, k] { return read(files[k]); });
    };
    launch(0);
    launch(1);
    for (std::size_t k = 0; k < files.size(); ++k) {
      auto tw = Clock::now();
      const Scan s = ahead[k].get();
      wait_s += since(tw);
      launch(k + 2);
      tw = Clock::now();
      add(s);
      add_s += since(tw);
      if (bars) bar(k + 1, files.size());
      if (after) after(k + 1);
    }
    if (say) say(fmt("scans: waited %.1f s for the reader, ", wait_s) + fmt("%.1f s accumulating", add_s));
  }

 private:
  struct Scan : io::ScanPoints {
    std::vector<Eigen::Vector3f> rays, loose;  // the evidence's samples (all points, in file order)
  };
  Scan read(const ScanInput& in) const {
    Scan out;
    std::size_t k = 0;
    static_cast<io::ScanPoints&>(out) = io::readScanPoints(in.path, [&](const Eigen::Vector3f& p) {
      ++k;
      if (rays_ && k % ray_stride_ == 0) out.rays.push_back(p);
      if (occ_ && k % occ_stride_ == 0 && occ_->keeps(p)) out.loose.push_back(p);
      return main_.keeps(p) || (density_ && density_->keeps(p));
    }, &in.pose);
    return out;
  }
  void add(const Scan& s) {
    if (rays_) rays_->addScan(s.pose.translation(), s.rays);
    if (occ_) occ_->add(s.loose);
    if (!density_) {
      main_.addKept(s.points, s.points_in_file);
      return;
    }
    for (auto* b : {&main_, density_}) {
      std::vector<Eigen::Vector3f> mine;
      mine.reserve(s.points.size());
      for (const auto& p : s.points)
        if (b->keeps(p)) mine.push_back(p);
      b->addKept(mine, s.points_in_file);
    }
  }
  check::MeasuredCloudBuilder& main_;
  check::MeasuredCloudBuilder* density_;
  check::RayEvidence* rays_ = nullptr;
  check::HallOccupancy* occ_ = nullptr;
  std::size_t ray_stride_ = 16, occ_stride_ = 2;
};

// The inputs, read (and checked) before any scan.
struct Inputs {
  io::WorldFiles world;
  std::shared_ptr<const world::Scene> prior;
  std::shared_ptr<const world::Scene> density_scene;  ///< == prior without truth
  bool have_truth = false;
  TruthInput truth;
  std::vector<RunScans> scans;
};

Inputs readInputs(const CheckJobOptions& opt, const Log& say) {
  Inputs in;
  in.world = io::loadWorld(opt.prior_dir);
  for (const auto& w : in.world.warnings) say("prior: " + w);
  const auto& W = in.world;
  in.prior = std::make_shared<const world::Scene>(world::buildScene(W.hall, W.layout, W.templates, W.layout_path));
  in.density_scene = in.prior;
  in.have_truth = !opt.truth.empty();
  if (in.have_truth) {
    in.truth = readTruthInput(opt.truth);
    requireTruthCoversPrior(W.layout, in.truth);
    const world::Layout moved = trueLayout(W.layout, in.truth);
    in.density_scene = std::make_shared<const world::Scene>(world::buildScene(W.hall, moved, W.templates, W.layout_path));
  }
  if (opt.cloud.empty()) {
    in.scans = scanLists(opt);
  } else {
    if (!fs::is_regular_file(opt.cloud)) throw IoError(opt.cloud + ": no such point cloud");
    in.scans.emplace_back();
    in.scans.back().run_dir = opt.cloud;
  }
  return in;
}

SeriesPoint seriesPoint(int nsp, const std::vector<check::ObjectResult>& objs, const TruthMap& truth,
                        const CheckParams& params) {
  SeriesPoint p;
  p.sps = nsp;
  const auto e = check::xyErrors(objs, truth);
  p.p50 = check::quantile(e, 0.5);
  p.p75 = check::quantile(e, 0.75);
  p.p90 = check::quantile(e, 0.9);
  for (const auto& o : objs) p.not_enough += o.status == check::ObjectStatus::NotEnoughData;
  for (double t : params.check.thresholds_m) p.cls.push_back(check::classify(objs, truth, t, params.report_border_m));
  return p;
}

// One registration of each extra run (Fig. 4.18 over missions).
void extraRuns(const CheckJobOptions& opt, const Inputs& in, const CheckParams& params, bool bars, const Log& say,
               std::vector<SeriesPoint>& series) {
  for (std::size_t r = 0; r + 1 < opt.run_dirs.size(); ++r) {
    say("run " + opt.run_dirs[r] + ": " + std::to_string(in.scans[r].scans.size()) + " scans");
    check::MeasuredCloudBuilder b(*in.prior, params.check);
    ScanFeed(b, nullptr).run(in.scans[r].scans, bars, {}, say);
    ProgressBar bar("objects");
    const auto objs = check::registerObjects(*in.prior, b.build(), params.check, bars ? bar.fn() : ProgressFn{});
    series.push_back(seriesPoint(static_cast<int>(in.scans[r].scans.size()), objs, in.truth.offsets, params));
  }
}

// True when the estimation's cloud already holds every point the density needs: each object's
// true box, widened by the density's search bound, lies inside its prior crop region (small moves
// such as 'nine'). Then the density needs no cloud of its own (saves reading time and memory).
bool priorRegionHolds(const world::Scene& prior, const world::Scene& truth, const check::CheckConfig& c) {
  for (std::size_t i = 0; i < prior.objects.size() && i < truth.objects.size(); ++i) {
    const auto &p = prior.objects[i].bounds, &t = truth.objects[i].bounds;
    const double m = c.crop_margin_m - c.density_max_m;
    if ((t.min.head<2>().array() < p.min.head<2>().array() - m).any() ||
        (t.max.head<2>().array() > p.max.head<2>().array() + m).any() ||
        t.max.z() + c.density_max_m > p.max.z() + c.crop_margin_z_m)
      return false;
  }
  return true;
}

// The main run's measured clouds (the estimation's; the density's when it differs), with the
// first-k-scan series checks on the way.
struct MainClouds {
  std::shared_ptr<const check::MeasuredCloud> measured, density;
  std::shared_ptr<check::RayEvidence> rays;
  std::shared_ptr<check::HallOccupancy> occupancy;
  std::size_t received = 0, kept = 0;
  double read_s = 0;
};

MainClouds readMainRun(const CheckJobOptions& opt, const Inputs& in, const CheckParams& params, bool bars,
                       const Log& say, std::vector<SeriesPoint>& series) {
  const auto& files = in.scans.back().scans;
  say("main run " + (opt.cloud.empty() ? opt.run_dirs.back() : opt.cloud) + ": " + std::to_string(files.size()) + " scans");
  const bool own_density =
      in.density_scene != in.prior && !priorRegionHolds(*in.prior, *in.density_scene, params.check);
  check::MeasuredCloudBuilder builder(*in.prior, params.check);
  std::unique_ptr<check::MeasuredCloudBuilder> dbuilder;
  if (own_density) dbuilder = std::make_unique<check::MeasuredCloudBuilder>(*in.density_scene, params.check);
  MainClouds c;
  c.rays = std::make_shared<check::RayEvidence>(*in.prior, params.check);
  c.occupancy = std::make_shared<check::HallOccupancy>(in.prior->hall, params.check);
  const auto t_read = Clock::now();
  double series_s = 0;
  if (!opt.cloud.empty()) {
    // One point cloud in the hall frame: no viewpoints, so no rays; the occupancy takes every
    // unexpected_stride-th point off floor and shell, as from scans.
    const auto cloud = io::readCloud(opt.cloud);
    const std::size_t stride = static_cast<std::size_t>(params.check.unexpected_stride);
    std::vector<Eigen::Vector3f> loose;
    for (std::size_t k = 0; k < cloud.points.size(); ++k)
      if ((k + 1) % stride == 0 && c.occupancy->keeps(cloud.points[k])) loose.push_back(cloud.points[k]);
    c.occupancy->add(loose);
    builder.add(cloud.points);
    if (dbuilder) dbuilder->add(cloud.points);
    say("cloud " + opt.cloud + ": " + std::to_string(cloud.points.size()) + " points");
  }
  ScanFeed feed(builder, dbuilder.get());
  feed.evidence(c.rays.get(), c.occupancy.get(), params.check);
  if (opt.cloud.empty()) feed.run(files, bars, [&](std::size_t k) {
    const auto& sp = opt.sp_series;
    if (std::find(sp.begin(), sp.end(), static_cast<int>(k)) == sp.end() || k == files.size()) return;
    const auto t = Clock::now();
    const auto objs = check::registerObjects(*in.prior, builder.build(), params.check);
    series.push_back(seriesPoint(static_cast<int>(k), objs, in.truth.offsets, params));
    series_s += since(t);
    say("series: " + std::to_string(k) + " scans checked");
  }, say);
  c.read_s = since(t_read) - series_s;
  c.measured = std::make_shared<const check::MeasuredCloud>(builder.build());
  c.density = own_density ? std::make_shared<const check::MeasuredCloud>(dbuilder->build()) : c.measured;
  c.received = builder.pointsReceived();
  c.kept = builder.pointsKept();
  if (c.measured->size() == 0)
    throw std::runtime_error((opt.cloud.empty() ? opt.run_dirs.back() : opt.cloud) + ": no measured point near any object of the prior (" +
                             std::to_string(c.received) + " points read; are the scans empty, or not in the world frame?)");
  say("measured cloud: " + std::to_string(c.received) + " points read, " + std::to_string(c.kept) + " near objects, " +
      std::to_string(c.measured->size()) + " voxels of " + fmt("%.1f mm", params.check.voxel_m * 1000));
  return c;
}

// Confusion matrices [border][threshold], the x-y errors, the headline border's index.
void classifyAgainstTruth(CheckJobResult& r) {
  const auto& cfg = r.params.check;
  for (std::size_t k = 0; k < cfg.borders_m.size(); ++k)
    if (std::abs(cfg.borders_m[k] - r.params.report_border_m) < 1e-9) r.report_border_index = k;
  if (!r.have_truth) return;
  for (double b : cfg.borders_m) {
    r.classification.emplace_back();
    for (double th : cfg.thresholds_m) r.classification.back().push_back(check::classify(r.objects, r.truth.offsets, th, b));
  }
  r.xy_errors = check::xyErrors(r.objects, r.truth.offsets);
}

void countObjects(CheckJobResult& r) {
  for (const auto& o : r.objects) {
    r.not_enough_data += o.status == check::ObjectStatus::NotEnoughData;
    r.missing += o.status == check::ObjectStatus::Missing;
    r.configuration_differs += o.status == check::ObjectStatus::Ok && o.configuration_differs;
    r.shifted_at_report_threshold += r.shifted(o);
  }
}

// The new classes against the truth: missing, configuration differs, the added objects found.
void evaluateFindings(CheckJobResult& r) {
  if (!r.have_truth) return;
  r.missing_eval = check::classifyMissing(r.objects, r.truth.offsets);
  r.configuration_eval = check::classifyConfiguration(r.objects, r.truth.offsets);
  r.added_matches = check::matchUnexpected(r.unexpected, r.truth.added);
}

}  // namespace

CheckJobResult computeCheck(const CheckJobOptions& opt, const CheckParams& params, const Log& log, bool bars) {
  const auto t_start = Clock::now();
  const Log say = [&](const std::string& s) {
    if (log) log(s);
  };
  params.check.checkValid();
  if (opt.run_dirs.empty() && opt.cloud.empty()) throw std::invalid_argument("computeCheck: no run directory");
  if (!opt.run_dirs.empty() && !opt.cloud.empty()) throw std::invalid_argument("computeCheck: run directories or a cloud, not both");
  const Inputs in = readInputs(opt, say);  // every input error before the scans are read
  CheckJobResult r;
  r.prior_dir = opt.prior_dir;
  r.run_dir = opt.cloud.empty() ? opt.run_dirs.back() : opt.cloud;
  r.from_cloud = !opt.cloud.empty();
  r.scans = in.scans.back().scans.size();
  r.scan_poses = in.scans.back();
  for (const auto& n : r.scan_poses.notes) say("scans: " + n);
  r.params = params;
  r.prior = in.prior;
  r.have_truth = in.have_truth;
  r.truth = in.truth;
  r.thesis = thesisReference(in.world.layout, in.have_truth ? &in.truth : nullptr);

  std::vector<SeriesPoint> series;
  extraRuns(opt, in, params, bars, say, series);
  const MainClouds clouds = readMainRun(opt, in, params, bars, say, series);
  r.measured = clouds.measured;
  r.points_read = clouds.received;
  r.points_kept = clouds.kept;
  r.timings.read_s = clouds.read_s;

  // Density: against the test model when the truth is known (Sec. 4.1.2), else the prior.
  auto t = Clock::now();
  ProgressBar dbar("density");
  r.density_model = in.density_scene != in.prior ? DensityModel::Truth : DensityModel::Prior;
  r.density_scene = in.density_scene;
  r.density = check::computeDensity(*in.density_scene, *clouds.density, params.check, bars ? dbar.fn() : ProgressFn{});
  r.timings.density_s = since(t);

  // Registration: the prior and the measured cloud only - never the truth.
  t = Clock::now();
  ProgressBar rbar("objects");
  r.objects = check::registerObjects(*in.prior, *clouds.measured, params.check, bars ? rbar.fn() : ProgressFn{});
  r.timings.registration_s = since(t);

  // Missing (rays through the prior surfaces) and unexpected equipment (unexplained occupancy).
  t = Clock::now();
  check::applyRayEvidence(r.objects, clouds.rays->counts(), params.check);
  r.rays_cast = clouds.rays->rays();
  r.unexpected = check::findUnexpected(*in.prior, r.objects, *clouds.occupancy, params.check);
  r.timings.evidence_s = since(t);

  countObjects(r);
  classifyAgainstTruth(r);
  evaluateFindings(r);
  if (r.have_truth || !series.empty()) series.push_back(seriesPoint(static_cast<int>(r.scans), r.objects, r.truth.offsets, params));
  std::sort(series.begin(), series.end(), [](const SeriesPoint& a, const SeriesPoint& b) { return a.sps < b.sps; });
  r.series = std::move(series);
  r.timings.total_s = since(t_start);
  return r;
}

CheckJobResult runCheckJob(const CheckJobOptions& opt, const CheckParams& params, const Log& log, bool bars) {
  io::StagingDir out(opt.out_dir, opt.overwrite);  // an existing report fails before any work
  CheckJobResult r = computeCheck(opt, params, log, bars);
  writeCheckReport(r, out.path());
  out.commit();
  return r;
}

}  // namespace ess::checkjob
