// The check job (Sec. 3.6.2, 4.3): inputs, the measured cloud, density, registration, the
// classification against the ground truth - as a value; check_report.cpp writes it.
#include "ess/check_job/check_job.hpp"
#include "format.hpp"

#include "ess/check_job/check_report.hpp"
#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>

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

  /// Reads `files` in order; `after(k)` runs after the k-th scan (1-based).
  void run(const std::vector<ScanInput>& files, bool bars, const std::function<void(std::size_t)>& after,
           const Log& say) {
    ProgressBar bar("scans");
    double wait_s = 0, add_s = 0;
    std::vector<std::future<io::ScanPoints>> ahead(files.size());
    auto launch = [&](std::size_t k) {
      if (k < files.size()) ahead[k] = std::async(std::launch::async, [this, &files, k] { return read(files[k]); });
    };
    launch(0);
    launch(1);
    for (std::size_t k = 0; k < files.size(); ++k) {
      auto tw = Clock::now();
      const io::ScanPoints s = ahead[k].get();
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
  io::ScanPoints read(const ScanInput& in) const {
    return io::readScanPoints(in.path, [this](const Eigen::Vector3f& p) { return main_.keeps(p) || (density_ && density_->keeps(p)); },
                              &in.pose);
  }
  void add(const io::ScanPoints& s) {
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
  in.scans = scanLists(opt);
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
  for (const auto& o : objs) p.not_enough += o.status != check::ObjectStatus::Ok;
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
  std::size_t received = 0, kept = 0;
  double read_s = 0;
};

MainClouds readMainRun(const CheckJobOptions& opt, const Inputs& in, const CheckParams& params, bool bars,
                       const Log& say, std::vector<SeriesPoint>& series) {
  const auto& files = in.scans.back().scans;
  say("main run " + opt.run_dirs.back() + ": " + std::to_string(files.size()) + " scans");
  const bool own_density =
      in.density_scene != in.prior && !priorRegionHolds(*in.prior, *in.density_scene, params.check);
  check::MeasuredCloudBuilder builder(*in.prior, params.check);
  std::unique_ptr<check::MeasuredCloudBuilder> dbuilder;
  if (own_density) dbuilder = std::make_unique<check::MeasuredCloudBuilder>(*in.density_scene, params.check);
  const auto t_read = Clock::now();
  double series_s = 0;
  ScanFeed(builder, dbuilder.get()).run(files, bars, [&](std::size_t k) {
    const auto& sp = opt.sp_series;
    if (std::find(sp.begin(), sp.end(), static_cast<int>(k)) == sp.end() || k == files.size()) return;
    const auto t = Clock::now();
    const auto objs = check::registerObjects(*in.prior, builder.build(), params.check);
    series.push_back(seriesPoint(static_cast<int>(k), objs, in.truth.offsets, params));
    series_s += since(t);
    say("series: " + std::to_string(k) + " scans checked");
  }, say);
  MainClouds c;
  c.read_s = since(t_read) - series_s;
  c.measured = std::make_shared<const check::MeasuredCloud>(builder.build());
  c.density = own_density ? std::make_shared<const check::MeasuredCloud>(dbuilder->build()) : c.measured;
  c.received = builder.pointsReceived();
  c.kept = builder.pointsKept();
  if (c.measured->size() == 0)
    throw std::runtime_error(opt.run_dirs.back() + ": no measured point near any object of the prior (" +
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
    r.not_enough_data += o.status != check::ObjectStatus::Ok;
    r.shifted_at_report_threshold += r.shifted(o);
  }
}

}  // namespace

CheckJobResult computeCheck(const CheckJobOptions& opt, const CheckParams& params, const Log& log, bool bars) {
  const auto t_start = Clock::now();
  const Log say = [&](const std::string& s) {
    if (log) log(s);
  };
  params.check.checkValid();
  if (opt.run_dirs.empty()) throw std::invalid_argument("computeCheck: no run directory");
  const Inputs in = readInputs(opt, say);  // every input error before the scans are read
  CheckJobResult r;
  r.prior_dir = opt.prior_dir;
  r.run_dir = opt.run_dirs.back();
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

  countObjects(r);
  classifyAgainstTruth(r);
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
