#include "check_job.hpp"

#include "report.hpp"

#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"

#include "ess/io/ini.hpp"

#include <algorithm>
#include <cstring>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::checkjob {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

using Ini = io::Ini;

// The points of a scan that the builder keeps, filtered as they are decoded (labels, the
// simulator's truth, are never read; points_in_file counts what the scan held).
io::ScanPoints readKeptPoints(const std::string& path, const check::MeasuredCloudBuilder& b) {
  return io::readScanPoints(path, [&b](const Eigen::Vector3f& p) { return b.keeps(p); });
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

CheckParams readCheckParams(const std::string& path) {
  const Ini ini(path);
  CheckParams p;
  auto& c = p.check;
  const std::string s = "check";
  c.voxel_m = ini.number(s, "voxel_m", c.voxel_m);
  c.floor_band_m = ini.number(s, "floor_band_m", c.floor_band_m);
  c.shell_band_m = ini.number(s, "shell_band_m", c.shell_band_m);
  c.crop_margin_m = ini.number(s, "crop_margin_m", c.crop_margin_m);
  c.crop_margin_z_m = ini.number(s, "crop_margin_z_m", c.crop_margin_z_m);
  c.icp_reference_density_per_m2 = ini.number(s, "icp_reference_density_per_m2", c.icp_reference_density_per_m2);
  c.density_reference_density_per_m2 = ini.number(s, "density_reference_density_per_m2", c.density_reference_density_per_m2);
  c.seed = ini.count(s, "seed", c.seed);
  c.icp_max_iterations = ini.integer(s, "icp_max_iterations", c.icp_max_iterations);
  c.icp_max_correspondence_m = ini.number(s, "icp_max_correspondence_m", c.icp_max_correspondence_m);
  c.icp_min_correspondence_m = ini.number(s, "icp_min_correspondence_m", c.icp_min_correspondence_m);
  c.icp_convergence_m = ini.number(s, "icp_convergence_m", c.icp_convergence_m);
  c.icp_max_points = ini.integer(s, "icp_max_points", c.icp_max_points);
  c.icp_damping = ini.number(s, "icp_damping", c.icp_damping);
  c.inlier_distance_m = ini.number(s, "inlier_distance_m", c.inlier_distance_m);
  c.coarse_below_fitness = ini.number(s, "coarse_below_fitness", c.coarse_below_fitness);
  c.coarse_window_m = ini.number(s, "coarse_window_m", c.coarse_window_m);
  c.coarse_step_m = ini.number(s, "coarse_step_m", c.coarse_step_m);
  c.coarse_yaw_window_rad = ini.number(s, "coarse_yaw_window_deg", c.coarse_yaw_window_rad * 180 / M_PI) * M_PI / 180;
  c.coarse_yaw_step_rad = ini.number(s, "coarse_yaw_step_deg", c.coarse_yaw_step_rad * 180 / M_PI) * M_PI / 180;
  c.coarse_max_points = ini.integer(s, "coarse_max_points", c.coarse_max_points);
  c.coarse_candidates = ini.integer(s, "coarse_candidates", c.coarse_candidates);
  c.wide_window_m = ini.number(s, "wide_window_m", c.wide_window_m);
  c.wide_step_m = ini.number(s, "wide_step_m", c.wide_step_m);
  c.wide_below_fitness = ini.number(s, "wide_below_fitness", c.wide_below_fitness);
  c.exclude_neighbour_points = ini.boolean(s, "exclude_neighbour_points", c.exclude_neighbour_points);
  c.neighbour_claim_m = ini.number(s, "neighbour_claim_m", c.neighbour_claim_m);
  c.second_pass = ini.boolean(s, "second_pass", c.second_pass);
  c.min_inliers = ini.integer(s, "min_inliers", c.min_inliers);
  c.min_seen_fraction = ini.number(s, "min_seen_fraction", c.min_seen_fraction);
  c.min_fitness = ini.number(s, "min_fitness", c.min_fitness);
  c.min_xy_constraint = ini.number(s, "min_xy_constraint", c.min_xy_constraint);
  c.seen_distance_m = ini.number(s, "seen_distance_m", c.seen_distance_m);
  c.density_max_m = ini.number(s, "density_max_m", c.density_max_m);
  c.density_map_cell_m = ini.number(s, "density_map_cell_m", c.density_map_cell_m);
  c.density_histogram_bin_m = ini.number(s, "density_histogram_bin_m", c.density_histogram_bin_m);
  c.thresholds_m = ini.numbers(s, "thresholds_m", c.thresholds_m);
  c.borders_m = ini.numbers(s, "borders_m", c.borders_m);
  c.num_threads = ini.integer(s, "num_threads", c.num_threads);
  p.report_threshold_m = ini.number("report", "threshold_m", p.report_threshold_m);
  p.report_border_m = ini.number("report", "border_m", p.report_border_m);
  try {
    c.checkValid();
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, std::string("[check] ") + e.what());
  }
  if (!(p.report_threshold_m > 0)) ini.fail("report", "threshold_m", ini.raw("report", "threshold_m"), "> 0");
  if (!(p.report_border_m > 0)) ini.fail("report", "border_m", ini.raw("report", "border_m"), "> 0");
  return p;
}

std::map<std::string, check::TruthOffset> readGroundTruth(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open the ground truth");
  std::map<std::string, check::TruthOffset> out;
  std::string line;
  int ln = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string w;
    while (std::getline(ss, w, ',')) f.push_back(w);
    if (!header) {
      if (f.size() < 6 || f[0] != "name" || f[1] != "dx_m" || f[2] != "dy_m")
        throw ParseError(path, ln, "expected the header name,dx_m,dy_m,dz_m,dyaw_rad,shifted");
      header = true;
      continue;
    }
    if (f.size() != 6) throw ParseError(path, ln, "expected 6 columns, found " + std::to_string(f.size()));
    check::TruthOffset t;
    double* v[4] = {&t.dx_m, &t.dy_m, &t.dz_m, &t.dyaw_rad};
    const char* col[4] = {"dx_m", "dy_m", "dz_m", "dyaw_rad"};
    for (int k = 0; k < 4; ++k) {
      char* end = nullptr;
      *v[k] = std::strtod(f[k + 1].c_str(), &end);
      if (f[k + 1].empty() || *end != '\0' || !std::isfinite(*v[k]))
        throw ParseError(path, ln, std::string("column ") + col[k] + ": '" + f[k + 1] + "' is not a number");
    }
    if (f[5] != "yes" && f[5] != "no") throw ParseError(path, ln, "column shifted: '" + f[5] + "' is not yes or no");
    t.shifted = f[5] == "yes";
    if (f[0].empty()) throw ParseError(path, ln, "empty name");
    if (!out.emplace(f[0], t).second) throw ParseError(path, ln, "duplicate name '" + f[0] + "'");
  }
  if (!header) throw ParseError(path, 0, "empty ground truth (no header)");
  return out;
}

std::vector<std::string> listScans(const std::string& run_dir) {
  if (!fs::is_directory(run_dir)) throw IoError(run_dir + ": not a directory");
  const std::string dir = fs::is_directory(run_dir + "/scans") ? run_dir + "/scans" : run_dir;
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const auto ext = e.path().extension().string();
    if (ext == ".ply" || ext == ".pcd") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw IoError(run_dir + ": no scans (expected scans/*.ply or scans/*.pcd)");
  return out;
}

namespace {

struct SeriesPoint {
  int sps = 0;
  double p50 = NAN, p75 = NAN, p90 = NAN;
  int not_enough = 0;
  std::vector<check::Classification> cls;
};

}  // namespace

CheckJobResult runCheckJob(const CheckJobOptions& opt, const CheckParams& params,
                           const std::function<void(const std::string&)>& log, bool bars) {
  const auto t_start = Clock::now();
  auto say = [&](const std::string& s) {
    if (log) log(s);
  };
  const check::CheckConfig& cfg = params.check;
  cfg.checkValid();
  if (opt.run_dirs.empty()) throw std::invalid_argument("runCheckJob: no run directory");
  // Inputs first: every error before any output exists.
  const auto world = io::loadWorld(opt.prior_dir);
  for (const auto& w : world.warnings) say("prior: " + w);
  const world::Scene scene = world::buildScene(world.hall, world.layout, world.templates, world.layout_path);
  std::map<std::string, check::TruthOffset> truth;
  const bool have_truth = !opt.truth.empty();
  std::string truth_path;
  if (have_truth) {
    truth_path = fs::is_directory(opt.truth) ? opt.truth + "/ground_truth.csv" : opt.truth;
    truth = readGroundTruth(truth_path);
  }
  std::vector<std::vector<std::string>> scans;
  for (const auto& r : opt.run_dirs) {
    auto s = listScans(r);
    if (opt.max_scans > 0 && static_cast<int>(s.size()) > opt.max_scans) s.resize(static_cast<std::size_t>(opt.max_scans));
    scans.push_back(std::move(s));
  }
  io::StagingDir out(opt.out_dir, opt.overwrite);
  CheckJobResult res;

  // Reads scan files on a second thread while the first accumulates.
  auto accumulate = [&](const std::vector<std::string>& files, check::MeasuredCloudBuilder& b,
                        const std::function<void(std::size_t)>& after) {
    ProgressBar bar("scans");
    double wait_s = 0, add_s = 0;
    // Two readers (parse + region filter) ahead of the accumulating thread.
    std::vector<std::future<io::ScanPoints>> ahead(files.size());
    auto launch = [&](std::size_t k) {
      if (k < files.size()) ahead[k] = std::async(std::launch::async, [&files, &b, k] { return readKeptPoints(files[k], b); });
    };
    launch(0);
    launch(1);
    for (std::size_t k = 0; k < files.size(); ++k) {
      auto tw = Clock::now();
      const io::ScanPoints s = ahead[k].get();
      wait_s += since(tw);
      launch(k + 2);
      tw = Clock::now();
      b.addKept(s.points, s.points_in_file);
      add_s += since(tw);
      if (bars) bar(k + 1, files.size());
      if (after) after(k + 1);
    }
    say(fmt("scans: waited %.1f s for the reader, ", wait_s) + fmt("%.1f s accumulating", add_s));
  };

  // Extra runs: one registration each (Fig. 4.18 over missions).
  std::vector<SeriesPoint> series;
  auto seriesPoint = [&](int nsp, const std::vector<check::ObjectResult>& objs) {
    SeriesPoint p;
    p.sps = nsp;
    const auto e = check::xyErrors(objs, truth);
    p.p50 = check::quantile(e, 0.5);
    p.p75 = check::quantile(e, 0.75);
    p.p90 = check::quantile(e, 0.9);
    for (const auto& o : objs) p.not_enough += o.status != check::ObjectStatus::Ok;
    for (double t : cfg.thresholds_m) p.cls.push_back(check::classify(objs, truth, t, params.report_border_m));
    series.push_back(p);
  };
  for (std::size_t r = 0; r + 1 < opt.run_dirs.size(); ++r) {
    say("run " + opt.run_dirs[r] + ": " + std::to_string(scans[r].size()) + " scans");
    check::MeasuredCloudBuilder b(scene, cfg);
    accumulate(scans[r], b, {});
    ProgressBar bar("objects");
    const auto objs = check::registerObjects(scene, b.build(), cfg, bars ? bar.fn() : ProgressFn{});
    seriesPoint(static_cast<int>(scans[r].size()), objs);
  }

  // The main run.
  const auto& main_scans = scans.back();
  say("main run " + opt.run_dirs.back() + ": " + std::to_string(main_scans.size()) + " scans");
  check::MeasuredCloudBuilder builder(scene, cfg);
  const auto t_read = Clock::now();
  double series_s = 0;
  accumulate(main_scans, builder, [&](std::size_t k) {
    if (std::find(opt.sp_series.begin(), opt.sp_series.end(), static_cast<int>(k)) == opt.sp_series.end() ||
        k == main_scans.size())
      return;
    const auto t = Clock::now();
    const auto objs = check::registerObjects(scene, builder.build(), cfg);
    seriesPoint(static_cast<int>(k), objs);
    series_s += since(t);
    say("series: " + std::to_string(k) + " scans checked");
  });
  res.read_s = since(t_read) - series_s;
  res.measured = std::make_shared<const check::MeasuredCloud>(builder.build());
  const check::MeasuredCloud& measured = *res.measured;
  if (measured.size() == 0)
    throw std::runtime_error(opt.run_dirs.back() + ": no measured point near any object of the prior (" +
                             std::to_string(builder.pointsReceived()) +
                             " points read; are the scans empty, or not in the world frame?)");
  say("measured cloud: " + std::to_string(builder.pointsReceived()) + " points read, " +
      std::to_string(builder.pointsKept()) + " near objects, " + std::to_string(measured.size()) + " voxels of " +
      fmt("%.1f mm", cfg.voxel_m * 1000));

  auto t = Clock::now();
  ProgressBar dbar("density");
  const check::DensityResult density = check::computeDensity(scene, measured, cfg, bars ? dbar.fn() : ProgressFn{});
  res.density_s = since(t);
  t = Clock::now();
  ProgressBar rbar("objects");
  res.objects = check::registerObjects(scene, measured, cfg, bars ? rbar.fn() : ProgressFn{});
  res.registration_s = since(t);
  const auto& objs = res.objects;
  if (have_truth || !series.empty()) seriesPoint(static_cast<int>(main_scans.size()), objs);
  std::sort(series.begin(), series.end(), [](const SeriesPoint& a, const SeriesPoint& b) { return a.sps < b.sps; });

  // ---- classification -----------------------------------------------------------------------
  std::vector<std::vector<check::Classification>> cls;  // [border][threshold]
  if (have_truth)
    for (double b : cfg.borders_m) {
      cls.emplace_back();
      for (double th : cfg.thresholds_m) cls.back().push_back(check::classify(objs, truth, th, b));
    }
  int ned = 0;
  for (const auto& o : objs) ned += o.status != check::ObjectStatus::Ok;
  const auto errors = have_truth ? check::xyErrors(objs, truth) : std::vector<double>{};

  // ---- pictures -------------------------------------------------------------------------------
  const auto* tp = have_truth ? &truth : nullptr;
  drawErrorMap(out.file("map_errors.png"), scene, objs, tp, params.report_threshold_m);
  drawErrorScatter(out.file("error_scatter.png"), objs, tp);
  drawDensity(out.file("density.png"), scene, density, cfg.density_max_m);
  const bool have_series = have_truth && series.size() >= 2;
  if (have_series) {
    std::vector<int> x;
    std::vector<double> a, b, c;
    for (const auto& s : series) {
      x.push_back(s.sps);
      a.push_back(s.p50);
      b.push_back(s.p75);
      c.push_back(s.p90);
    }
    drawPercentiles(out.file("percentiles.png"), x, a, b, c);
  }

  // ---- objects.csv ------------------------------------------------------------------------------
  {
    std::ostringstream o;
    o << "name,template,category,status,reason,dx_m,dy_m,dz_m,droll_rad,dpitch_rad,dyaw_rad,shifted,fitness,rmse_m,"
         "inliers,crop_points,excluded_points,seen_fraction,xy_constraint,coarse_search,density_median_m,"
         "density_within_1cm,truth_dx_m,truth_dy_m,truth_dyaw_rad,truth_shifted,error_x_m,error_y_m\n";
    char b[512];
    for (std::size_t i = 0; i < objs.size(); ++i) {
      const auto& r = objs[i];
      const auto& d = density.per_object[i];
      const bool ok = r.status == check::ObjectStatus::Ok;
      std::snprintf(b, sizeof b, "%s,%s,%s,%s,\"%s\",%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%s,%.4f,%.6f,%zu,%zu,%zu,%.4f,%.2f,%d,%.6f,%.4f",
                    r.name.c_str(), r.template_name.c_str(), r.category.c_str(), check::toString(r.status), r.reason.c_str(),
                    r.dx_m, r.dy_m, r.dz_m, r.droll_rad, r.dpitch_rad, r.dyaw_rad,
                    !ok ? "unknown" : check::isShifted(r.dx_m, r.dy_m, params.report_threshold_m) ? "yes" : "no",
                    r.fitness, r.rmse_m, r.inliers, r.crop_points, r.excluded_points, r.seen_fraction, r.xy_constraint,
                    r.coarse_search ? 1 : 0, d.median_m, d.within_1cm);
      o << b;
      const auto it = truth.find(r.name);
      if (it != truth.end()) {
        std::snprintf(b, sizeof b, ",%.6f,%.6f,%.6f,%s,%.6f,%.6f\n", it->second.dx_m, it->second.dy_m, it->second.dyaw_rad,
                      it->second.shifted ? "yes" : "no", ok ? r.dx_m - it->second.dx_m : NAN, ok ? r.dy_m - it->second.dy_m : NAN);
        o << b;
      } else {
        o << ",,,,,,\n";
      }
    }
    io::writeFileAtomic(out.file("objects.csv"), o.str());
  }

  // ---- summary ----------------------------------------------------------------------------------
  Json s = Json::object();
  s["check.prior"] = opt.prior_dir;
  s["check.run"] = opt.run_dirs.back();
  s["check.scans"] = static_cast<unsigned long>(main_scans.size());
  s["check.objects"] = static_cast<unsigned long>(objs.size());
  s["check.not_enough_data"] = ned;
  int listed = 0;
  for (const auto& o : objs) listed += o.status == check::ObjectStatus::Ok && check::isShifted(o.dx_m, o.dy_m, params.report_threshold_m);
  s["check.shifted_at_report_threshold"] = listed;
  s["check.measured_points_read"] = static_cast<unsigned long>(builder.pointsReceived());
  s["check.measured_voxels"] = static_cast<unsigned long>(measured.size());
  s["check.density_median_m"] = density.overall.median_m;
  s["check.density_within_1cm"] = density.overall.within_1cm;
  if (have_truth) {
    // Headline: border = report border (0.02 m by default); per threshold.
    std::size_t bi = 0;
    for (std::size_t k = 0; k < cfg.borders_m.size(); ++k)
      if (std::abs(cfg.borders_m[k] - params.report_border_m) < 1e-9) bi = k;
    for (std::size_t k = 0; k < cfg.thresholds_m.size(); ++k) {
      const std::string key = fmt("%g", cfg.thresholds_m[k]);
      const auto& c = cls[bi][k].matrix;
      s["check.accuracy@" + key] = c.accuracy();
      s["check.sensitivity@" + key] = c.sensitivity();
    }
    s["check.border_m"] = cfg.borders_m[bi];
    s["check.median_xy_error_m"] = check::quantile(errors, 0.5);
    s["check.p90_xy_error_m"] = check::quantile(errors, 0.9);
  }
  res.total_s = since(t_start);
  s["check.read_s"] = res.read_s;
  s["check.density_s"] = res.density_s;
  s["check.registration_s"] = res.registration_s;
  s["check.runtime_s"] = res.total_s;
  res.summary = s;

  // ---- report.md / report.html --------------------------------------------------------------
  std::ostringstream md;
  md << "# Installation check\n\n";
  md << "Prior world `" << opt.prior_dir << "`, run `" << opt.run_dirs.back() << "` (" << main_scans.size()
     << " scans)" << (have_truth ? ", ground truth `" + truth_path + "`" : std::string()) << ".\n\n";
  md << "## Shifted objects (|dx| or |dy| > " << fmt("%.3g", params.report_threshold_m) << " m)\n\n";
  {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < objs.size(); ++i)
      if (objs[i].status == check::ObjectStatus::Ok && check::isShifted(objs[i].dx_m, objs[i].dy_m, params.report_threshold_m))
        idx.push_back(i);
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
      return std::hypot(objs[a].dx_m, objs[a].dy_m) > std::hypot(objs[b].dx_m, objs[b].dy_m);
    });
    if (idx.empty()) md << "None.\n\n";
    else {
      md << "| object | template | dx (m) | dy (m) | dz (m) | dyaw (deg) | fitness | seen |"
         << (have_truth ? " true dx (m) | true dy (m) |" : "") << "\n|---|---|---:|---:|---:|---:|---:|---:|"
         << (have_truth ? "---:|---:|" : "") << "\n";
      for (auto i : idx) {
        const auto& r = objs[i];
        md << "| " << r.name << " | " << r.template_name << " | " << fmt("%+.3f", r.dx_m) << " | " << fmt("%+.3f", r.dy_m)
           << " | " << fmt("%+.3f", r.dz_m) << " | " << fmt("%+.1f", r.dyaw_rad * 180 / M_PI) << " | "
           << fmt("%.2f", r.fitness) << " | " << fmt("%.0f %%", 100 * r.seen_fraction) << " |";
        if (have_truth) {
          const auto it = truth.find(r.name);
          if (it != truth.end()) md << " " << fmt("%+.3f", it->second.dx_m) << " | " << fmt("%+.3f", it->second.dy_m) << " |";
          else md << " | |";
        }
        md << "\n";
      }
      md << "\n";
    }
  }
  md << "## Not enough data (" << ned << " objects: never reported as in place)\n\n";
  if (ned == 0) md << "None.\n\n";
  else {
    md << "| object | reason | crop points | seen |\n|---|---|---:|---:|\n";
    for (const auto& r : objs)
      if (r.status != check::ObjectStatus::Ok)
        md << "| " << r.name << " | " << r.reason << " | " << r.crop_points << " | " << fmt("%.0f %%", 100 * r.seen_fraction) << " |\n";
    md << "\n";
  }
  if (have_truth) {
    md << "## Classification against the ground truth\n\n";
    md << "Matrices are written as TN FP / FN TP (positive = shifted) in the layout of Tab. 4.1 / 4.7; objects with "
          "not enough data are left out of the matrices (" << ned << ").\n\n";
    md << "| border \\ threshold";
    for (double th : cfg.thresholds_m) md << " | " << fmt("%.3g m", th);
    md << " |\n|---";
    for (std::size_t k = 0; k < cfg.thresholds_m.size(); ++k) md << "|---";
    md << "|\n";
    for (std::size_t b = 0; b < cfg.borders_m.size(); ++b) {
      md << "| border " << fmt("%.3g m", cfg.borders_m[b]);
      for (const auto& c : cls[b]) md << " | " << c.matrix.tn << " " << c.matrix.fp << " / " << c.matrix.fn << " " << c.matrix.tp;
      md << " |\n";
    }
    md << "\n| border \\ threshold (accuracy, sensitivity)";
    for (double th : cfg.thresholds_m) md << " | " << fmt("%.3g m", th);
    md << " |\n|---";
    for (std::size_t k = 0; k < cfg.thresholds_m.size(); ++k) md << "|---";
    md << "|\n";
    for (std::size_t b = 0; b < cfg.borders_m.size(); ++b) {
      md << "| border " << fmt("%.3g m", cfg.borders_m[b]);
      for (const auto& c : cls[b]) md << " | " << fmt("%.3f", c.matrix.accuracy()) << ", " << fmt("%.3f", c.matrix.sensitivity());
      md << " |\n";
    }
    md << "\nx-y position error of the judged objects: median " << fmt("%.4f m", check::quantile(errors, 0.5))
       << ", 75th percentile " << fmt("%.4f m", check::quantile(errors, 0.75)) << ", 90th percentile "
       << fmt("%.4f m", check::quantile(errors, 0.9)) << ".\n\n";
    const bool factory = scene.objects.size() >= 200 && opt.prior_dir.find("factory") != std::string::npos;
    int nshift = 0;
    for (const auto& [_, tt] : truth) nshift += tt.shifted;
    if (factory) {
      md << "### The thesis's figures (simulated factory, Sec. 4.3)\n\n";
      if (nshift <= 12) {
        md << "The 'nine' world (9 objects shifted by 0.10-0.20 m), thesis Tab. 4.7 (TN FP / FN TP), against this run "
              "(border " << fmt("%.3g m", params.report_border_m) << "):\n\n";
        md << "| experiment | 0.005 m | 0.01 m | 0.02 m | 0.05 m |\n|---|---|---|---|---|\n";
        md << "| thesis Exp 1 after 25 SPs | 165 76 / 0 9 | 214 27 / 0 9 | 227 14 / 0 9 | 235 6 / 0 9 |\n";
        md << "| thesis Exp 2 after 25 SPs | 174 67 / 0 9 | 217 24 / 0 9 | 236 5 / 0 9 | 239 5 / 0 9 |\n";
        md << "| thesis Exp 1 after 40 SPs | 201 40 / 0 9 | 234 7 / 0 9 | 239 2 / 0 9 | 240 1 / 0 9 |\n";
        md << "| thesis Exp 2 after 40 SPs | 206 35 / 0 9 | 233 8 / 0 9 | 241 0 / 0 9 | 241 0 / 0 9 |\n";
        md << "| thesis Naex 2 (Tab. 4.1) | 119 122 / 0 9 | 222 19 / 0 9 | 241 0 / 0 9 | 241 0 / 0 9 |\n";
        std::size_t bi = 0;
        for (std::size_t k = 0; k < cfg.borders_m.size(); ++k)
          if (std::abs(cfg.borders_m[k] - params.report_border_m) < 1e-9) bi = k;
        md << "| **this run, " << main_scans.size() << " SPs** |";
        for (const auto& c : cls[bi]) md << " " << c.matrix.tn << " " << c.matrix.fp << " / " << c.matrix.fn << " " << c.matrix.tp << " |";
        md << "\n\nThesis accuracy at 0.02 m after 25 SPs: 0.944 (Exp 1), 0.980 (Exp 2); 1.0 only after 40 SPs "
              "(Exp 2). Thesis median x-y error about 0.002 m at every number of SPs; the 90th percentile above 0.01 m "
              "after 25 SPs (Fig. 4.18).\n\n";
      } else {
        md << "The 'small' world (1/3 of the objects shifted by N(0, 0.01 m^2)): the thesis's accuracy never reached 1, "
              "its best was about 0.95 with the border equal to the threshold (Fig. 4.24); its median x-y error was "
              "below 0.006 m and the 90th percentile about 0.07 m (Exp 3) and 0.01 m (Exp 4) (Fig. 4.23).\n\n";
      }
    }
  }
  md << "## Density (Fig. 3.10, 4.17)\n\n";
  md << "Reference points (" << density.overall.points << ", " << fmt("%.0f", cfg.density_reference_density_per_m2)
     << " per m^2 on the objects' prior surfaces) to the nearest measured point: mean " << fmt("%.4f m", density.overall.mean_m)
     << ", median " << fmt("%.4f m", density.overall.median_m) << ", 90th percentile " << fmt("%.4f m", density.overall.p90_m)
     << "; " << fmt("%.1f %%", 100 * density.overall.within_1cm) << " within 1 cm, "
     << fmt("%.1f %%", 100 * density.overall.unseen) << " at or beyond " << fmt("%.2f m", cfg.density_max_m)
     << " (unseen, including faces no scanner can see such as bottoms).\n\n";
  md << "## Pictures\n\n";
  std::vector<std::pair<std::string, std::string>> pics = {
      {"map_errors.png", "Objects over the map coloured by each coordinate's error (Fig. 3.11, 4.19)"},
      {"error_scatter.png", "Error scatter with +-1 and +-2 cm lines (Fig. 4.4)"},
      {"density.png", "Density heat map and histogram (Fig. 4.17)"}};
  if (have_series) pics.emplace_back("percentiles.png", "Error percentiles against the number of SPs (Fig. 4.18)");
  for (const auto& [f, cap] : pics) md << "### " << cap << "\n\n![" << cap << "](" << f << ")\n\n";
  if (!series.empty()) {
    md << "## Against the number of SPs\n\n| SPs | median (m) | p75 (m) | p90 (m) | not enough data |";
    for (double th : cfg.thresholds_m) md << " acc@" << fmt("%g", th) << " |";
    md << "\n|---:|---:|---:|---:|---:|";
    for (std::size_t k = 0; k < cfg.thresholds_m.size(); ++k) md << "---:|";
    md << "\n";
    for (const auto& p : series) {
      md << "| " << p.sps << " | " << fmt("%.4f", p.p50) << " | " << fmt("%.4f", p.p75) << " | " << fmt("%.4f", p.p90) << " | "
         << p.not_enough << " |";
      for (const auto& c : p.cls) md << " " << fmt("%.3f", c.matrix.accuracy()) << " |";
      md << "\n";
    }
    md << "\n";
  }
  md << "## Timing\n\nreading and downsampling the scans " << fmt("%.1f s", res.read_s) << ", density "
     << fmt("%.1f s", res.density_s) << ", registration " << fmt("%.1f s", res.registration_s) << ", total "
     << fmt("%.1f s", res.total_s) << ". Every object's numbers are in `objects.csv`.\n";
  io::writeFileAtomic(out.file("report.md"), md.str());

  // HTML: the markdown's content, tables and inline pictures.
  {
    std::ostringstream h;
    h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Installation check</title><style>"
         "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
         "td,th{border:1px solid #aaa;padding:2px 6px;text-align:right}img{max-width:100%}</style></head><body>\n";
    std::istringstream in(md.str());
    std::string line;
    bool table = false, header_row = false;
    auto esc = [](const std::string& s) {
      std::string o;
      for (char c : s) o += c == '<' ? std::string("&lt;") : c == '>' ? std::string("&gt;") : c == '&' ? std::string("&amp;") : std::string(1, c);
      return o;
    };
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == '|') {
        if (line.find("|---") == 0) continue;
        if (!table) {
          h << "<table>\n";
          table = header_row = true;
        }
        h << "<tr>";
        std::string cell;
        std::istringstream cs(line.substr(1));
        while (std::getline(cs, cell, '|')) h << (header_row ? "<th>" : "<td>") << esc(cell) << (header_row ? "</th>" : "</td>");
        h << "</tr>\n";
        header_row = false;
        continue;
      }
      if (table) {
        h << "</table>\n";
        table = false;
      }
      if (line.rfind("![", 0) == 0) {
        const auto a = line.find("](") + 2, b = line.find(')', a);
        const std::string f = line.substr(a, b - a);
        h << "<p><img alt=\"" << f << "\" src=\"data:image/png;base64," << base64(io::readFile(out.file(f))) << "\"></p>\n";
      } else if (line.rfind("### ", 0) == 0) h << "<h3>" << esc(line.substr(4)) << "</h3>\n";
      else if (line.rfind("## ", 0) == 0) h << "<h2>" << esc(line.substr(3)) << "</h2>\n";
      else if (line.rfind("# ", 0) == 0) h << "<h1>" << esc(line.substr(2)) << "</h1>\n";
      else if (!line.empty()) h << "<p>" << esc(line) << "</p>\n";
    }
    if (table) h << "</table>\n";
    h << "</body></html>\n";
    io::writeFileAtomic(out.file("report.html"), h.str());
  }
  io::writeFileAtomic(out.file("summary.json"), s.dump(2) + "\n");
  out.commit();
  return res;
}

}  // namespace ess::checkjob
