// The mission report: the log, the planner's SPs, the registration and the check of one robot
// mission, evaluated against the simulator's truth, as one document (Markdown and HTML).
#include "ess/mission_report/mission_report.hpp"

#include "ess/check_job/document.hpp"
#include "ess/common/error.hpp"
#include "ess/draw/text.hpp"
#include "ess/io/csv.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/nbs/coverage.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pictures.hpp"
#include "ess/world/projection.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

namespace ess::report {
namespace fs = std::filesystem;
namespace doc = checkjob::doc;

namespace {

std::string fmt(double v, int prec = 2) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

/// A CSV with a header as maps (column -> text); empty when the file is missing.
std::vector<std::map<std::string, std::string>> readCsvRows(const std::string& path) {
  std::vector<std::map<std::string, std::string>> out;
  if (!fs::exists(path)) return out;
  const auto rows = io::readCsvFile(path);
  if (rows.empty()) return out;
  const auto& h = rows[0];
  for (std::size_t r = 1; r < rows.size(); ++r) {
    std::map<std::string, std::string> m;
    for (std::size_t c = 0; c < h.size() && c < rows[r].size(); ++c) m[h[c]] = rows[r][c];
    out.push_back(std::move(m));
  }
  return out;
}

double num(const std::map<std::string, std::string>& m, const std::string& k, double fallback = NAN) {
  const auto it = m.find(k);
  if (it == m.end() || it->second.empty()) return fallback;
  try {
    return std::stod(it->second);
  } catch (...) {
    return fallback;
  }
}
std::string str(const std::map<std::string, std::string>& m, const std::string& k) {
  const auto it = m.find(k);
  return it == m.end() ? std::string() : it->second;
}

void writePng(const std::string& path, const cv::Mat& img) {
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", img, buf)) throw IoError(path + ": PNG encoding failed");
  io::writeFileAtomic(path, std::string(buf.begin(), buf.end()));
}

struct SpRow {
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  bool scanned = true;
  std::string label, reason;
};

/// The path over the plan: the prior's obstacles, the true path (green), the estimate
/// (magenta), the SPs scanned (numbered) and skipped (red crosses), the start.
void drawPath(const std::string& path, const world::Grid2D& g, const MissionLog& L, const std::vector<SpRow>& sps,
              const Eigen::Vector2d& start, const std::string& title) {
  const int scale = std::clamp(1100 / std::max(1, g.width), 1, 8);
  const int ml = 20, mt = 44, mb = 56;
  cv::Mat img(g.height * scale + mt + mb, g.width * scale + 2 * ml, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i)
      if (g.at(i, j))
        cv::rectangle(img, cv::Rect(ml + i * scale, mt + (g.height - 1 - j) * scale, scale, scale), cv::Scalar(150, 60, 20),
                      cv::FILLED);
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround(ml + (x - g.origin.x()) / g.resolution * scale)),
                     static_cast<int>(std::lround(mt + (g.height - (y - g.origin.y()) / g.resolution) * scale)));
  };
  auto polyline = [&](const std::vector<StampedPose2>& p, const cv::Scalar& c, int w) {
    std::vector<cv::Point> pts;
    for (const auto& s : p) {
      const auto q = px(s.x, s.y);
      if (pts.empty() || std::abs(pts.back().x - q.x) + std::abs(pts.back().y - q.y) >= 1) pts.push_back(q);
    }
    if (pts.size() >= 2) cv::polylines(img, pts, false, c, w, cv::LINE_AA);
  };
  polyline(L.truth, cv::Scalar(60, 170, 60), 3);
  polyline(L.estimate, cv::Scalar(255, 0, 255), 1);
  cv::circle(img, px(start.x(), start.y()), 9, cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
  for (const auto& s : sps) {
    const auto p = px(s.xy.x(), s.xy.y());
    if (s.scanned) {
      cv::circle(img, p, 6, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
      cv::putText(img, s.label, p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
      cv::putText(img, s.label, p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    } else {
      cv::line(img, p + cv::Point(-7, -7), p + cv::Point(7, 7), cv::Scalar(0, 0, 230), 3, cv::LINE_AA);
      cv::line(img, p + cv::Point(-7, 7), p + cv::Point(7, -7), cv::Scalar(0, 0, 230), 3, cv::LINE_AA);
    }
  }
  draw::drawTitle(img, title, {ml, 28}, 0.6);
  int lx = ml;
  const int by = img.rows - 22;
  auto legend = [&](const std::string& t, const cv::Scalar& c) {
    cv::rectangle(img, cv::Rect(lx, by - 10, 14, 14), c, cv::FILLED);
    cv::putText(img, t, {lx + 20, by + 2}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    lx += 30 + static_cast<int>(t.size()) * 9;
  };
  legend("obstacle (prior)", cv::Scalar(150, 60, 20));
  legend("true path", cv::Scalar(60, 170, 60));
  legend("estimated path", cv::Scalar(255, 0, 255));
  legend("SP scanned", cv::Scalar(0, 0, 0));
  legend("SP unreachable", cv::Scalar(0, 0, 230));
  legend("start", cv::Scalar(0, 160, 0));
  writePng(path, img);
}

/// y against x (the localization error in mm against the distance driven), with a grid.
void drawXY(const std::string& path, const std::vector<double>& x, const std::vector<double>& y, const std::string& xl,
            const std::string& yl, const std::string& title) {
  const int W = 1000, H = 520, L = 80, R = 30, T = 60, B = 70;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double xmax = 1e-9, ymax = 1e-9;
  for (double v : x) xmax = std::max(xmax, v);
  for (double v : y) ymax = std::max(ymax, v);
  ymax *= 1.1;
  auto P = [&](double a, double b) {
    return cv::Point(L + static_cast<int>(a / xmax * (W - L - R)), T + static_cast<int>((1 - b / ymax) * (H - T - B)));
  };
  cv::rectangle(img, {L, T}, {W - R, H - B}, cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 5; ++k) {
    const auto p = P(0, ymax * k / 5.0);
    cv::line(img, {L, p.y}, {W - R, p.y}, cv::Scalar(225, 225, 225), 1);
    cv::putText(img, fmt(ymax * k / 5.0, 1), {L - 60, p.y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const auto q = P(xmax * k / 5.0, 0);
    cv::putText(img, fmt(xmax * k / 5.0, 0), {q.x - 12, H - B + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  std::vector<cv::Point> pts;
  for (std::size_t i = 0; i < x.size() && i < y.size(); ++i) pts.push_back(P(x[i], y[i]));
  if (pts.size() >= 2) cv::polylines(img, pts, false, cv::Scalar(200, 60, 0), 1, cv::LINE_AA);
  cv::putText(img, xl, {W / 2 - 80, H - 25}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, yl, {10, T - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  draw::drawTitle(img, title, {L, 28}, 0.6);
  writePng(path, img);
}

Eigen::Isometry3d isoOf(const io::ScanHeader& h) { return h.pose; }

double yawOf(const Eigen::Isometry3d& p) {
  const Eigen::Vector3d xa = p.linear().col(0);
  return std::atan2(xa.y(), xa.x());
}
double wrapDeg(double a) { return std::atan2(std::sin(a), std::cos(a)) * 180.0 / M_PI; }

}  // namespace

std::vector<std::string> missionLogFiles(const std::string& run_dir) {
  std::vector<std::string> f;
  if (fs::exists(run_dir + "/lcm.log")) f.push_back(run_dir + "/lcm.log");
  for (int k = 1; fs::exists(run_dir + "/lcm." + std::to_string(k) + ".log"); ++k) f.push_back(run_dir + "/lcm." + std::to_string(k) + ".log");
  if (f.empty()) throw IoError(run_dir + ": no lcm.log (the mission's recording; [deploy] logger = true)");
  return f;
}

Json writeMissionReport(const MissionReportOptions& opt) {
  const std::string& run = opt.run_dir;
  const MissionLog L = readMissionLog(missionLogFiles(run));
  const LocalizationError E = localizationError(L.truth, L.estimate);
  const auto worlds = pipeline::loadOfflineWorlds(opt.prior_dir, opt.truth_dir, opt.resolution_m);

  // The planner's SPs (scanned and skipped) and what it said.
  std::vector<SpRow> sps;
  int unreachable = 0;
  const auto sp_rows = readCsvRows(run + "/planner/sps.csv");
  for (const auto& r : sp_rows) {
    SpRow s;
    s.xy = {num(r, "x_m", 0), num(r, "y_m", 0)};
    s.scanned = str(r, "status") != "skipped";
    s.reason = str(r, "reason");
    s.label = str(r, "index");
    if (!s.scanned) ++unreachable;
    sps.push_back(s);
  }
  if (sp_rows.empty())  // no planner output: the scans' own positions
    for (std::size_t k = 0; k < L.scans.size(); ++k) sps.push_back({L.scans[k].position.head<2>(), true, std::to_string(k + 1), ""});

  // Registered poses by scan file name.
  std::map<std::string, Eigen::Isometry3d> registered;
  std::map<std::string, bool> reg_failed;
  if (fs::exists(run + "/registration/poses.csv"))
    for (const auto& row : io::readScanPoses(run + "/registration/poses.csv")) {
      if (row.registered) registered[row.scan] = row.pose;
      else reg_failed[row.scan] = true;
    }

  // Per scan: its pose errors before and after registration, and the coverage after it
  // (the terrestrial model of the scans so far at their true poses against the truth).
  struct ScanRow {
    std::string name;
    double t_s = 0, est_err_mm = NAN, reg_err_mm = NAN, corr_mm = NAN, corr_yaw_deg = NAN, S = NAN, SM = NAN;
    std::string status = "not registered";
  };
  std::vector<ScanRow> rows;
  nbs::DynamicModel ter(worlds.geometry);
  nbs::IntegrateOptions io_opt;
  io_opt.operator_filter = false;
  io_opt.eraser_period = 0;
  io_opt.max_range_m = 60.0;
  const int stride = std::max(1, opt.coverage_stride);
  for (const auto& s : L.scans) {
    ScanRow r;
    r.name = fs::path(s.path).filename().string();
    r.t_s = s.t_s;
    if (!fs::exists(s.path)) {
      r.status = "missing file";
      rows.push_back(r);
      continue;
    }
    const auto h = io::readScanHeader(s.path);
    const Eigen::Isometry3d est = isoOf(h);
    const std::string truth_path = io::truthPathOf(s.path);
    std::optional<Eigen::Isometry3d> truth;
    if (fs::exists(truth_path)) truth = io::readScanTruth(truth_path).pose;
    if (truth) r.est_err_mm = (est.translation() - truth->translation()).norm() * 1e3;
    const auto it = registered.find(r.name);
    if (it != registered.end()) {
      r.status = "registered";
      r.corr_mm = (it->second.translation() - est.translation()).norm() * 1e3;
      r.corr_yaw_deg = wrapDeg(yawOf(it->second) - yawOf(est));
      if (truth) r.reg_err_mm = (it->second.translation() - truth->translation()).norm() * 1e3;
    } else if (reg_failed.count(r.name)) {
      r.status = "failed";
    }
    if (truth) {
      std::size_t k = 0;
      const auto pts = io::readScanPoints(s.path, [&](const Eigen::Vector3f&) { return (k++ % static_cast<std::size_t>(stride)) == 0; }, &*truth);
      ter.integrateScan(*truth, pts.points, io_opt);
      const auto c = nbs::compareModels(worlds.truth, ter.grid());
      r.S = nbs::similarityS(c);
      r.SM = nbs::similaritySM(c);
    }
    rows.push_back(r);
  }

  // Summary keys: the mission, the localization, and what registration and the check wrote.
  Json keys = Json::object();
  keys["mission.state_final"] = L.final_state.empty() ? std::string("none") : L.final_state;
  keys["mission.reached_end_of_experiment"] = L.reached_end;
  keys["mission.scans"] = static_cast<unsigned long>(L.scans.size());
  keys["mission.scan_failures"] = static_cast<unsigned long>(L.scan_failures.size());
  keys["mission.contacts"] = L.contacts;
  keys["mission.unreachable_sps"] = unreachable;
  keys["mission.path_m"] = E.path_m;
  keys["mission.sim_s"] = L.sim_s;
  if (opt.wall_s >= 0) keys["mission.wall_s"] = opt.wall_s;
  keys["localization.ate_xy_m"] = E.ate_xy_m;
  keys["localization.max_xy_m"] = E.max_xy_m;
  keys["localization.ate_yaw_deg"] = E.ate_yaw_deg;
  keys["localization.poses"] = static_cast<unsigned long>(E.err_xy_m.size());
  if (!rows.empty() && std::isfinite(rows.back().S)) {
    keys["mission.coverage_S_final"] = rows.back().S;
    keys["mission.coverage_SM_final"] = rows.back().SM;
  }
  Json summary = Json::object();
  if (!opt.summary_path.empty() && fs::exists(opt.summary_path)) summary = Json::parse(io::readFile(opt.summary_path));
  for (const auto& [k, v] : keys.items()) summary[k] = v;

  // The pictures and the document, staged and committed together.
  io::StagingDir out(run + "/report", true);
  const world::Grid2D proj =
      world::projectLayers(worlds.geometry, worlds.prior.data(), static_cast<std::uint8_t>(raycast::VoxelState::Occupied), 0.1, 0.9);
  drawPath(out.file("path.png"), proj, L, sps, worlds.start_xy,
           "Mission path: " + std::to_string(L.scans.size()) + " scans, " + fmt(E.path_m, 1) + " m, " +
               std::to_string(unreachable) + " SPs unreachable");
  {
    std::vector<double> mm;
    for (double e : E.err_xy_m) mm.push_back(e * 1e3);
    drawXY(out.file("localization_error.png"), E.along_m, mm, "distance driven [m]", "x-y error [mm]",
           "Localization error along the path (LOCALIZATION_POSE vs the simulator's truth): ATE " + fmt(E.ate_xy_m * 100, 2) +
               " cm, max " + fmt(E.max_xy_m * 100, 2) + " cm");
  }
  {
    std::vector<std::vector<double>> series(2);
    for (const auto& r : rows) {
      series[0].push_back(std::isfinite(r.S) ? r.S : 0.0);
      series[1].push_back(std::isfinite(r.SM) ? r.SM : 0.0);
    }
    pipeline::drawSeriesPlot(out.file("coverage.png"), series, {"S terrestrial", "S_M terrestrial"}, "scan", "similarity",
                             "Coverage after every scan (terrestrial scans at their true poses vs the hall)");
  }
  std::string timeline;
  for (const auto& c : {run + "/mission_timeline.png", run + "/controller/mission_timeline.png"})
    if (fs::exists(c)) {
      fs::copy_file(c, out.file("timeline.png"));
      timeline = "timeline.png";
      break;
    }

  doc::Document d;
  d.title = "Mission report";
  d.heading(1, {doc::text("Mission report: " + fs::path(run).filename().string())});
  d.paragraph({doc::strong(L.reached_end ? "The mission ended in END_OF_EXPERIMENT. " : "The mission did not reach END_OF_EXPERIMENT. "),
               doc::text(std::to_string(L.scans.size()) + " terrestrial scans, " + std::to_string(unreachable) +
                         " SPs unreachable, " + std::to_string(L.contacts) + " contacts with the hall, " + fmt(E.path_m, 1) +
                         " m driven in " + fmt(L.sim_s, 0) + " s of simulated time" +
                         (opt.wall_s >= 0 ? " (" + fmt(opt.wall_s, 0) + " s wall)" : std::string()) + ".")});
  {
    doc::Table t;
    t.header = {{doc::text("key")}, {doc::text("value")}};
    t.right = {false, true};
    for (const char* k : {"mission.state_final", "mission.scans", "mission.contacts", "mission.unreachable_sps", "mission.path_m",
                          "mission.sim_s", "mission.wall_s", "localization.ate_xy_m", "localization.max_xy_m",
                          "registration.pose_error_mm_max", "registration.pose_error_mm_median", "check.accuracy@0.02",
                          "check.sensitivity@0.02", "check.median_xy_error_m", "mission.coverage_S_final"}) {
      if (!summary.contains(k)) continue;
      const auto& v = summary[k];
      t.rows.push_back({{doc::code(k)}, {doc::text(v.is_number_float() ? fmt(v.get<double>(), 4) : v.dump())}});
    }
    d.table(t);
  }
  d.heading(2, {doc::text("Path over the plan")});
  d.picture("path.png", "The true path (green) and the estimated one (magenta) over the prior's obstacles; SPs numbered, unreachable ones crossed.");
  if (!sps.empty()) {
    doc::Table t;
    t.header = {{doc::text("SP")}, {doc::text("x [m]")}, {doc::text("y [m]")}, {doc::text("status")}, {doc::text("reason")}};
    t.right = {true, true, true, false, false};
    for (const auto& s : sps)
      t.rows.push_back({{doc::text(s.label)}, {doc::text(fmt(s.xy.x()))}, {doc::text(fmt(s.xy.y()))},
                        {doc::text(s.scanned ? "scanned" : "unreachable")}, {doc::text(s.reason)}});
    d.table(t);
  }
  d.heading(2, {doc::text("Mission states")});
  if (!timeline.empty()) d.picture(timeline, "The controller's states over simulated time.");
  {
    doc::Table t;
    t.header = {{doc::text("t [s]")}, {doc::text("state")}, {doc::text("SPs done")}, {doc::text("cause")}};
    t.right = {true, false, true, false};
    for (const auto& s : L.states)
      t.rows.push_back({{doc::text(fmt(s.t_s, 1))}, {doc::text(s.name)}, {doc::text(std::to_string(s.sps_done))}, {doc::text(s.cause)}});
    d.table(t);
  }
  d.heading(2, {doc::text("Localization")});
  d.picture("localization_error.png", "x-y error of LOCALIZATION_POSE against the simulator's pose along the path.");
  d.heading(2, {doc::text("Scans and their registration")});
  {
    doc::Table t;
    t.header = {{doc::text("scan")}, {doc::text("t [s]")}, {doc::text("estimated pose error [mm]")}, {doc::text("correction [mm]")},
                {doc::text("correction yaw [deg]")}, {doc::text("registered pose error [mm]")}, {doc::text("status")},
                {doc::text("S after it")}};
    t.right = {false, true, true, true, true, true, false, true};
    for (const auto& r : rows)
      t.rows.push_back({{doc::code(r.name)}, {doc::text(fmt(r.t_s, 0))}, {doc::text(fmt(r.est_err_mm, 1))}, {doc::text(fmt(r.corr_mm, 1))},
                        {doc::text(fmt(r.corr_yaw_deg, 3))}, {doc::text(fmt(r.reg_err_mm, 2))}, {doc::text(r.status)},
                        {doc::text(fmt(r.S, 3))}});
    d.table(t);
  }
  d.heading(2, {doc::text("Coverage")});
  d.picture("coverage.png", "S and S_M (Eq. 3.7, 3.8) of the terrestrial scans so far against the hall.");
  d.heading(2, {doc::text("Installation check")});
  {
    doc::Table t;
    t.header = {{doc::text("key")}, {doc::text("value")}};
    t.right = {false, true};
    for (const auto& [k, v] : summary.items())
      if (k.rfind("check.", 0) == 0 && !v.is_object() && !v.is_array())
        t.rows.push_back({{doc::code(k)}, {doc::text(v.is_number_float() ? fmt(v.get<double>(), 4) : v.dump())}});
    d.table(t);
  }
  d.paragraph({doc::text("The check's own report: "), doc::code("check/report.html"), doc::text("; the registration's: "),
               doc::code("registration/report.html"), doc::text(".")});
  io::writeFileAtomic(out.file("report.md"), doc::toMarkdown(d));
  const std::string dir = out.path();
  io::writeFileAtomic(out.file("report.html"), doc::toHtml(d, [&](const std::string& f) { return io::readFile(dir + "/" + f); }));
  out.commit();
  if (!opt.summary_path.empty()) io::writeFileAtomic(opt.summary_path, summary.dump(2) + "\n");
  return keys;
}

}  // namespace ess::report
