// The check report's writers: summary.json, objects.csv, the report document (Markdown, HTML).
#include "ess/check_job/check_report.hpp"
#include "format.hpp"

#include "ess/check_job/check_pictures.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/world_io.hpp"
#include "ess/world/primitives.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace ess::checkjob {
namespace {

using namespace detail;

Inline matrixCell(const check::Confusion& m) { return cell(matrixText(m)); }

// ---- summary.json -----------------------------------------------------------------------------

void addTruthKeys(Json& s, const CheckJobResult& r) {
  const auto& cfg = r.params.check;
  const auto& headline = r.classification[r.report_border_index];
  for (std::size_t k = 0; k < cfg.thresholds_m.size(); ++k) {
    const std::string key = fmt("%g", cfg.thresholds_m[k]);
    s["check.accuracy@" + key] = headline[k].matrix.accuracy();
    s["check.sensitivity@" + key] = headline[k].matrix.sensitivity();
  }
  s["check.border_m"] = cfg.borders_m[r.report_border_index];
  s["check.median_xy_error_m"] = check::quantile(r.xy_errors, 0.5);
  s["check.p90_xy_error_m"] = check::quantile(r.xy_errors, 0.9);
  const ShiftedDensity sd = shiftedDensity(r);
  s["check.density_shifted_objects"] = sd.objects;
  s["check.density_shifted_median_m"] = sd.median_m;
  s["check.density_shifted_undercovered"] = sd.undercovered;
  // The findings of a real hall against the truth (the 'real' preset).
  auto events = [&s](const std::string& k, const check::EventCounts& e) {
    s["check." + k + "_tp"] = e.tp;
    s["check." + k + "_fp"] = e.fp;
    s["check." + k + "_fn"] = e.fn;
  };
  events("missing", r.missing_eval);
  events("configuration", r.configuration_eval);
  int found = 0;
  double centre = 0, size = 0;
  for (const auto& m : r.added_matches)
    if (m.cluster) {
      ++found;
      centre = std::max(centre, m.centre_error_m);
      size = std::max(size, m.size_error_m);
    }
  s["check.added_objects"] = static_cast<unsigned long>(r.added_matches.size());
  s["check.added_found"] = found;
  s["check.added_max_centre_error_m"] = centre;
  s["check.added_max_size_error_m"] = size;
  s["check.unexpected_unmatched"] = static_cast<int>(r.unexpected.size()) - found;
}

}  // namespace

Eigen::Vector2d rescanPosition(const world::Scene& prior, std::size_t i) {
  const auto& o = prior.objects[i];
  const Eigen::Vector2d c = o.bounds.center().head<2>();
  const double r = 0.5 * o.bounds.size().head<2>().norm() + 1.2;
  Eigen::Vector2d best = c;
  double best_clear = -1;
  for (int k = 0; k < 16; ++k) {
    const double a = k * M_PI / 8;
    const Eigen::Vector2d p = c + r * Eigen::Vector2d(std::cos(a), std::sin(a));
    if (!prior.hall.inside(p, 0.6)) continue;
    double clear = 1e9;
    for (const auto& q : prior.objects) {
      const Eigen::Vector2d lo = q.bounds.min.head<2>(), hi = q.bounds.max.head<2>();
      const Eigen::Vector2d d = (lo - p).cwiseMax(p - hi).cwiseMax(Eigen::Vector2d::Zero());
      clear = std::min(clear, d.norm());
    }
    for (const auto& pl : prior.hall.pillars)
      clear = std::min(clear, std::max(0.0, (pl - p).cwiseAbs().maxCoeff() - 0.5 * prior.hall.pillar_size_m));
    if (clear > best_clear + 1e-9) {
      best_clear = clear;
      best = p;
    }
  }
  return best;
}

world::Layout candidateLayout(const CheckJobResult& r) {
  world::Layout l;
  for (const auto& u : r.unexpected) {
    world::LayoutObject o;
    o.name = "unexpected_" + std::to_string(u.id);
    o.xyz = Eigen::Vector3d(u.centre.x(), u.centre.y(), u.z_min_m < 0.15 ? 0.0 : u.z_min_m);
    o.rpy = Eigen::Vector3d(0, 0, u.yaw_rad);
    o.filename = o.name + ".obj";
    l.objects.push_back(o);
  }
  return l;
}

void writeCandidates(const CheckJobResult& r, const std::string& dir) {
  const world::Layout l = candidateLayout(r);
  std::vector<world::TemplateModel> boxes;
  for (std::size_t k = 0; k < r.unexpected.size(); ++k) {
    const auto& u = r.unexpected[k];
    const double z0 = l.objects[k].xyz.z(), h = std::max(0.01, u.z_max_m - z0);
    world::Mesh m = world::prim::box(Eigen::Vector3d(std::max(0.01, u.size_x_m), std::max(0.01, u.size_y_m), h),
                                     Eigen::Vector3d(0, 0, 0.5 * h));
    boxes.push_back(world::TemplateModel{l.objects[k].name, "unexpected", m, {}});
  }
  std::ostringstream o;
  o << "# Candidate layout rows for the equipment the check found but the twin does not know (ess-check).\n"
       "# Paste the rows into the twin's layout.tsv and copy templates/ (boxes of the measured size).\n";
  world::writeLayout(o, l);
  std::filesystem::create_directories(dir);
  io::writeFileAtomic(dir + "/layout.tsv", o.str());
  io::writeTemplates(dir + "/templates", boxes);
}

ShiftedDensity shiftedDensity(const CheckJobResult& r) {
  ShiftedDensity s;
  std::vector<double> medians;
  for (std::size_t i = 0; i < r.objects.size() && i < r.density.per_object.size(); ++i) {
    const check::TruthOffset* t = r.truthOf(r.objects[i].name);
    if (!t || !t->shifted) continue;
    medians.push_back(r.density.per_object[i].median_m);
    s.undercovered += r.density.per_object[i].median_m >= 0.5 * r.params.check.density_max_m;
  }
  s.objects = static_cast<int>(medians.size());
  s.median_m = check::quantile(medians, 0.5);
  return s;
}

Json summaryJson(const CheckJobResult& r) {
  Json s = Json::object();
  s["check.prior"] = r.prior_dir;
  s["check.run"] = r.run_dir;
  s["check.scans"] = static_cast<unsigned long>(r.scans);
  s["check.objects"] = static_cast<unsigned long>(r.objects.size());
  s["check.not_enough_data"] = r.not_enough_data;
  s["check.missing"] = r.missing;
  s["check.configuration_differs"] = r.configuration_differs;
  s["check.unexpected"] = static_cast<unsigned long>(r.unexpected.size());
  s["check.rays_cast"] = static_cast<unsigned long>(r.rays_cast);
  s["check.shifted_at_report_threshold"] = r.shifted_at_report_threshold;
  s["check.measured_points_read"] = static_cast<unsigned long>(r.points_read);
  s["check.measured_voxels"] = static_cast<unsigned long>(r.measured ? r.measured->size() : 0);
  s["check.density_model"] = toString(r.density_model);
  s["check.density_median_m"] = r.density.overall.median_m;
  s["check.density_within_1cm"] = r.density.overall.within_1cm;
  const RunScans& sp = r.scan_poses;
  const int kinds = (sp.registered > 0) + (sp.estimated > 0) + (sp.ground_truth > 0);
  s["check.scan_poses"] = r.from_cloud ? "cloud" : kinds > 1 ? "mixed" : sp.estimated > 0 ? "estimated" : sp.ground_truth > 0 ? "ground_truth" : "registered";
  s["check.scans_registered"] = sp.registered;
  s["check.scans_estimated"] = sp.estimated;
  s["check.scans_ground_truth"] = sp.ground_truth;
  s["check.scans_left_out"] = static_cast<unsigned long>(sp.failed.size());
  s["check.poses_file"] = sp.poses_file;
  if (r.have_truth) addTruthKeys(s, r);
  s["check.read_s"] = r.timings.read_s;
  s["check.density_s"] = r.timings.density_s;
  s["check.registration_s"] = r.timings.registration_s;
  s["check.evidence_s"] = r.timings.evidence_s;
  s["check.runtime_s"] = r.timings.total_s;
  return s;
}

// ---- objects.csv ------------------------------------------------------------------------------

namespace {
// RFC 4180: a field with a comma, a quote or a line break is quoted, its quotes doubled.
std::string csvField(const std::string& v) {
  if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
}  // namespace

std::string objectsCsv(const CheckJobResult& res) {
  std::ostringstream o;
  o << "name,template,category,status,reason,dx_m,dy_m,dz_m,droll_rad,dpitch_rad,dyaw_rad,shifted,fitness,rmse_m,"
       "inliers,crop_points,excluded_points,seen_fraction,xy_constraint,coarse_search,density_median_m,"
       "density_within_1cm,articulated,by_base,configuration_differs,deviating_fraction,upper_points,rays_through,rays_hit,"
       "truth_dx_m,truth_dy_m,truth_dyaw_rad,truth_shifted,error_x_m,error_y_m\n";
  char b[512];
  for (std::size_t i = 0; i < res.objects.size(); ++i) {
    const auto& r = res.objects[i];
    const auto& d = res.density.per_object[i];
    const bool ok = r.status == check::ObjectStatus::Ok;
    o << csvField(r.name) << "," << csvField(r.template_name) << "," << csvField(r.category) << ","
      << check::toString(r.status) << "," << csvField(r.reason);
    std::snprintf(b, sizeof b, ",%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%s,%.4f,%.6f,%zu,%zu,%zu,%.4f,%.2f,%d,%.6f,%.4f",
                  r.dx_m, r.dy_m, r.dz_m, r.droll_rad, r.dpitch_rad, r.dyaw_rad,
                  !ok ? "unknown" : res.shifted(r) ? "yes" : "no", r.fitness, r.rmse_m, r.inliers, r.crop_points,
                  r.excluded_points, r.seen_fraction, r.xy_constraint, r.coarse_search ? 1 : 0, d.median_m, d.within_1cm);
    o << b;
    std::snprintf(b, sizeof b, ",%d,%d,%d,%.4f,%zu,%zu,%zu", r.articulated ? 1 : 0, r.by_base ? 1 : 0,
                  r.configuration_differs ? 1 : 0, r.deviating_fraction, r.upper_points, r.rays_through, r.rays_hit);
    o << b;
    if (const check::TruthOffset* t = res.truthOf(r.name)) {
      std::snprintf(b, sizeof b, ",%.6f,%.6f,%.6f,%s,%.6f,%.6f\n", t->dx_m, t->dy_m, t->dyaw_rad, t->shifted ? "yes" : "no",
                    ok ? r.dx_m - t->dx_m : NAN, ok ? r.dy_m - t->dy_m : NAN);
      o << b;
    } else {
      o << ",,,,,,\n";
    }
  }
  return o.str();
}

// ---- the report document ----------------------------------------------------------------------
namespace {

void addIntro(doc::Document& d, const CheckJobResult& r) {
  Inline p = r.from_cloud ? Inline{text("Prior world "), doc::code(r.prior_dir), text(", one point cloud "), doc::code(r.run_dir),
                                   text(" (hall frame, no viewpoints: no rays cast)")}
                          : Inline{text("Prior world "), doc::code(r.prior_dir), text(", run "), doc::code(r.run_dir),
                                   text(" (" + std::to_string(r.scans) + " scans)")};
  if (r.have_truth) {
    p.push_back(text(", ground truth "));
    p.push_back(doc::code(r.truth.csv_path));
  }
  p.push_back(text("."));
  d.paragraph(p);
}

// Where the scans' poses came from (issue #13 item 4): prominent when unregistered.
void addScanPoses(doc::Document& d, const CheckJobResult& r) {
  const RunScans& sp = r.scan_poses;
  if (sp.estimated > 0)
    d.paragraph({doc::strong("Warning: " + std::to_string(sp.estimated) + " of " + std::to_string(r.scans) +
                        " scans were checked on their UNREGISTERED estimated poses (--use-estimated-poses). Pose errors "
                        "of centimetres make objects look shifted or unseen: register the scans first (ess-register).")});
  Inline p = {text("Scan poses: " + std::to_string(sp.registered) + " registered, " + std::to_string(sp.estimated) +
                   " estimated, " + std::to_string(sp.ground_truth) + " ground truth (flagged)")};
  if (!sp.poses_file.empty()) {
    p.push_back(text("; registered poses from "));
    p.push_back(doc::code(sp.poses_file));
  }
  p.push_back(text("; " + std::to_string(sp.failed.size()) + " left out."));
  d.paragraph(p);
  for (const auto& n : sp.notes) d.paragraph({text(n)});
}

// Shifted objects first, the largest offset first (Sec. 3.6.2).
void addShifted(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Shifted objects (|dx| or |dy| > " + fmt("%.3g", r.params.report_threshold_m) + " m)")});
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < r.objects.size(); ++i)
    if (r.shifted(r.objects[i])) idx.push_back(i);
  if (idx.empty()) return d.paragraph({text("None.")});
  const auto& o = r.objects;
  std::sort(idx.begin(), idx.end(),
            [&](std::size_t a, std::size_t b) { return std::hypot(o[a].dx_m, o[a].dy_m) > std::hypot(o[b].dx_m, o[b].dy_m); });
  doc::Table t;
  for (const char* h : {"object", "template", "dx (m)", "dy (m)", "dz (m)", "dyaw (deg)", "fitness", "seen"}) t.header.push_back(cell(h));
  if (r.have_truth)
    for (const char* h : {"true dx (m)", "true dy (m)"}) t.header.push_back(cell(h));
  t.right.assign(t.header.size(), true);
  t.right[0] = t.right[1] = false;
  for (auto i : idx) {
    const auto& x = o[i];
    std::vector<Inline> row = {cell(x.name), cell(x.template_name), cell(fmt("%+.3f", x.dx_m)), cell(fmt("%+.3f", x.dy_m)),
                               cell(fmt("%+.3f", x.dz_m)), cell(fmt("%+.1f", x.dyaw_rad * 180 / M_PI)),
                               cell(fmt("%.2f", x.fitness)), cell(fmt("%.0f %%", 100 * x.seen_fraction))};
    if (r.have_truth) {
      const check::TruthOffset* tr = r.truthOf(x.name);
      row.push_back(cell(tr ? fmt("%+.3f", tr->dx_m) : ""));
      row.push_back(cell(tr ? fmt("%+.3f", tr->dy_m) : ""));
    }
    t.rows.push_back(std::move(row));
  }
  d.table(std::move(t));
}

void addNotEnoughData(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Not enough data (" + std::to_string(r.not_enough_data) + " objects: never reported as in place)")});
  if (r.not_enough_data == 0) return d.paragraph({text("None.")});
  d.paragraph({text("Scan again from the position given (the free spot around the object farthest from the other "
                    "objects), or from any other side the scans missed.")});
  doc::Table t{{cell("object"), cell("reason"), cell("crop points"), cell("seen"), cell("rays through / hit"),
                cell("scan again near (x, y m)")},
               {false, false, true, true, true, true},
               {}};
  for (std::size_t i = 0; i < r.objects.size(); ++i) {
    const auto& x = r.objects[i];
    if (x.status != check::ObjectStatus::NotEnoughData) continue;
    std::string where;
    if (r.prior && i < r.prior->objects.size()) {
      const Eigen::Vector2d p = rescanPosition(*r.prior, i);
      where = fmt("%.1f", p.x()) + ", " + fmt("%.1f", p.y());
    }
    t.rows.push_back({cell(x.name), cell(x.reason), cell(std::to_string(x.crop_points)), cell(fmt("%.0f %%", 100 * x.seen_fraction)),
                      cell(std::to_string(x.rays_through) + " / " + std::to_string(x.rays_hit)), cell(where)});
  }
  d.table(std::move(t));
}

void addMissing(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Missing objects (" + std::to_string(r.missing) + ": the scanners saw through where they should stand)")});
  if (r.missing == 0) return d.paragraph({text("None.")});
  doc::Table t{{cell("object"), cell("template"), cell("prior x (m)"), cell("prior y (m)"), cell("rays through"),
                cell("rays on its surface"), cell("evidence")},
               {false, false, true, true, true, true, false},
               {}};
  for (std::size_t i = 0; i < r.objects.size(); ++i) {
    const auto& x = r.objects[i];
    if (x.status != check::ObjectStatus::Missing) continue;
    const bool have = r.prior && i < r.prior->objects.size();
    const Eigen::Vector3d o = have ? Eigen::Vector3d(r.prior->objects[i].pose.translation()) : Eigen::Vector3d::Constant(NAN);
    t.rows.push_back({cell(x.name), cell(x.template_name), cell(have ? fmt("%.2f", o.x()) : ""),
                      cell(have ? fmt("%.2f", o.y()) : ""), cell(std::to_string(x.rays_through)),
                      cell(std::to_string(x.rays_hit)), cell(x.reason)});
  }
  d.table(std::move(t));
  d.paragraph({text("Rays: every " + std::to_string(r.params.check.ray_stride) + "th point of each scan (" +
                    std::to_string(r.rays_cast) + " in all), cast from the scan's pose; \"through\": it returned more than " +
                    fmt("%.2f m", r.params.check.ray_tolerance_m) + " beyond the object's prior surface.")});
}

void addConfiguration(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Configuration differs (" + std::to_string(r.configuration_differs) +
                     " articulated objects: judged by their base, the rest deviates from the twin)")});
  if (r.configuration_differs == 0) return d.paragraph({text("None.")});
  doc::Table t{{cell("object"), cell("template"), cell("base"), cell("dx (m)"), cell("dy (m)"), cell("surface deviating"),
                cell("points compared")},
               {false, false, false, true, true, true, true},
               {}};
  for (const auto& x : r.objects) {
    if (x.status != check::ObjectStatus::Ok || !x.configuration_differs) continue;
    t.rows.push_back({cell(x.name), cell(x.template_name), cell(r.shifted(x) ? "shifted" : "in place"),
                      cell(fmt("%+.3f", x.dx_m)), cell(fmt("%+.3f", x.dy_m)), cell(fmt("%.0f %%", 100 * x.deviating_fraction)),
                      cell(std::to_string(x.upper_points))});
  }
  d.table(std::move(t));
  d.paragraph({text("\"Surface deviating\": of the measured points above the base, those farther than " +
                    fmt("%.2f m", r.params.check.config_deviation_m) +
                    " from the template at the base's pose. Update the twin's joint configuration; the base decides "
                    "in place / shifted.")});
}

void addUnexpected(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Unexpected equipment (" + std::to_string(r.unexpected.size()) + " clusters the twin does not explain)")});
  if (r.unexpected.empty()) return d.paragraph({text("None.")});
  doc::Table t{{cell("cluster"), cell("x (m)"), cell("y (m)"), cell("footprint (m)"), cell("yaw (deg)"), cell("height (m)"),
                cell("points")},
               {false, true, true, true, true, true, true},
               {}};
  for (const auto& u : r.unexpected)
    t.rows.push_back({cell("unexpected_" + std::to_string(u.id)), cell(fmt("%.2f", u.centre.x())), cell(fmt("%.2f", u.centre.y())),
                      cell(fmt("%.2f", u.size_x_m) + " x " + fmt("%.2f", u.size_y_m)), cell(fmt("%.0f", u.yaw_rad * 180 / M_PI)),
                      cell(fmt("%.2f", u.z_max_m)), cell(std::to_string(u.points))});
  d.table(std::move(t));
  d.paragraph({text("Candidate layout rows (layout.tsv format) with box templates of the measured size are in "),
               doc::code("candidates/layout.tsv"), text(" and "), doc::code("candidates/templates/"),
               text(": paste the rows into the twin's layout and copy the templates (or replace them by the real models).")});
}

void addFindingsAgainstTruth(doc::Document& d, const CheckJobResult& r) {
  if (r.truth.added.empty() && r.missing_eval.tp + r.missing_eval.fn == 0 &&
      r.configuration_eval.tp + r.configuration_eval.fn == 0)
    return;
  d.heading(2, {text("Findings against the ground truth")});
  const auto& m = r.missing_eval;
  const auto& c = r.configuration_eval;
  d.paragraph({text("Missing: " + std::to_string(m.tp) + " of " + std::to_string(m.tp + m.fn) + " removed objects found, " +
                    std::to_string(m.fp) + " false. Configuration differs: " + std::to_string(c.tp) + " of " +
                    std::to_string(c.tp + c.fn) + " re-posed manipulators found, " + std::to_string(c.fp) + " false.")});
  if (r.added_matches.empty()) return;
  doc::Table t{{cell("added object"), cell("cluster"), cell("centre error (m)"), cell("footprint error (m)"), cell("height error (m)")},
               {false, false, true, true, true},
               {}};
  for (const auto& a : r.added_matches)
    t.rows.push_back({cell(a.name), cell(a.cluster ? "unexpected_" + std::to_string(a.cluster) : "not found"),
                      cell(a.cluster ? fmt("%.3f", a.centre_error_m) : ""), cell(a.cluster ? fmt("%.3f", a.size_error_m) : ""),
                      cell(a.cluster ? fmt("%.3f", a.height_error_m) : "")});
  d.table(std::move(t));
}

void addActionSummary(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("What to act on")});
  d.paragraph({text(std::to_string(r.shifted_at_report_threshold) + " shifted, " + std::to_string(r.missing) + " missing, " +
                    std::to_string(r.configuration_differs) + " in another configuration, " +
                    std::to_string(r.unexpected.size()) + " unexpected, " + std::to_string(r.not_enough_data) +
                    " not enough data (scan again); the other " +
                    std::to_string(r.objects.size() - static_cast<std::size_t>(r.shifted_at_report_threshold + r.missing +
                                                                               r.not_enough_data)) +
                    " objects are in place.")});
}

// One table of the [border][threshold] classification, each cell by `value`.
template <class Value>
doc::Table borderThresholdTable(const CheckJobResult& r, const std::string& corner, Value value) {
  const auto& cfg = r.params.check;
  doc::Table t;
  t.header.push_back(cell(corner));
  for (double th : cfg.thresholds_m) t.header.push_back(cell(fmt("%.3g m", th)));
  t.right.assign(t.header.size(), true);
  t.right[0] = false;
  for (std::size_t b = 0; b < cfg.borders_m.size(); ++b) {
    std::vector<Inline> row = {cell("border " + fmt("%.3g m", cfg.borders_m[b]))};
    for (const auto& c : r.classification[b]) row.push_back(value(c.matrix));
    t.rows.push_back(std::move(row));
  }
  return t;
}

void addClassification(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Classification against the ground truth")});
  d.paragraph({text("Matrices are written as TN FP / FN TP (positive = shifted) in the layout of Tab. 4.1 / 4.7; objects "
                    "with not enough data are left out of the matrices (" + std::to_string(r.not_enough_data) + ").")});
  d.table(borderThresholdTable(r, "border \\ threshold", matrixCell));
  d.table(borderThresholdTable(r, "border \\ threshold (accuracy, sensitivity)", [](const check::Confusion& m) {
    return cell(fmt("%.3f", m.accuracy()) + ", " + fmt("%.3f", m.sensitivity()));
  }));
  d.paragraph({text("x-y position error of the judged objects: median " + fmt("%.4f m", check::quantile(r.xy_errors, 0.5)) +
                    ", 75th percentile " + fmt("%.4f m", check::quantile(r.xy_errors, 0.75)) + ", 90th percentile " +
                    fmt("%.4f m", check::quantile(r.xy_errors, 0.9)) + ".")});
  addThesisComparison(d, r);
}

void addDensity(doc::Document& d, const CheckJobResult& r) {
  const auto& s = r.density.overall;
  const auto& cfg = r.params.check;
  d.heading(2, {text("Density (Fig. 3.10, 4.17)")});
  const std::string where = r.density_model == DensityModel::Truth
                                ? "on the objects' surfaces at their true poses (the test model, Sec. 4.1.2)"
                                : "on the objects' prior surfaces";
  d.paragraph({text("Reference points (" + std::to_string(s.points) + ", " +
                    fmt("%.0f", cfg.density_reference_density_per_m2) + " per m^2 " + where +
                    ") to the nearest measured point: mean " + fmt("%.4f m", s.mean_m) + ", median " +
                    fmt("%.4f m", s.median_m) + ", 90th percentile " + fmt("%.4f m", s.p90_m) + "; " +
                    fmt("%.1f %%", 100 * s.within_1cm) + " within 1 cm, " + fmt("%.1f %%", 100 * s.unseen) +
                    " at or beyond " + fmt("%.2f m", cfg.density_max_m) +
                    " (unseen, including faces no scanner can see such as bottoms). Density model: "),
               doc::strong(toString(r.density_model)), text(".")});
  if (!r.have_truth) return;
  const ShiftedDensity sd = shiftedDensity(r);
  d.paragraph({text("The " + std::to_string(sd.objects) + " objects shifted in truth: median of their median distances " +
                    fmt("%.4f m", sd.median_m) + "; " + std::to_string(sd.undercovered) +
                    " undercovered (median distance at least " + fmt("%.2f m", 0.5 * r.params.check.density_max_m) +
                    ", half the cap).")});
}

void addPictures(doc::Document& d, const CheckJobResult& r) {
  d.heading(2, {text("Pictures")});
  d.picture("map_errors.png", "Objects over the map coloured by each coordinate's error (Fig. 3.11, 4.19)");
  d.picture("error_scatter.png", "Error scatter with +-1 and +-2 cm lines (Fig. 4.4)");
  d.picture("density.png", "Density heat map and histogram (Fig. 4.17)");
  if (r.havePercentiles()) d.picture("percentiles.png", "Error percentiles against the number of SPs (Fig. 4.18)");
}

void addSeries(doc::Document& d, const CheckJobResult& r) {
  if (r.series.empty()) return;
  d.heading(2, {text("Against the number of SPs")});
  doc::Table t{{cell("SPs"), cell("median (m)"), cell("p75 (m)"), cell("p90 (m)"), cell("not enough data")}, {}, {}};
  for (double th : r.params.check.thresholds_m) t.header.push_back(cell("acc@" + fmt("%g", th)));
  t.right.assign(t.header.size(), true);
  for (const auto& p : r.series) {
    std::vector<Inline> row = {cell(std::to_string(p.sps)), cell(fmt("%.4f", p.p50)), cell(fmt("%.4f", p.p75)),
                               cell(fmt("%.4f", p.p90)), cell(std::to_string(p.not_enough))};
    for (const auto& c : p.cls) row.push_back(cell(fmt("%.3f", c.matrix.accuracy())));
    t.rows.push_back(std::move(row));
  }
  d.table(std::move(t));
}

void addTiming(doc::Document& d, const CheckJobResult& r) {
  const auto& t = r.timings;
  d.heading(2, {text("Timing")});
  d.paragraph({text("reading and downsampling the scans " + fmt("%.1f s", t.read_s) + ", density " + fmt("%.1f s", t.density_s) +
                    ", registration " + fmt("%.1f s", t.registration_s) + ", total " + fmt("%.1f s", t.total_s) +
                    ". Every object's numbers are in "),
               doc::code("objects.csv"), text(".")});
}

}  // namespace

doc::Document reportDocument(const CheckJobResult& r) {
  doc::Document d;
  d.title = "Installation check";
  addIntro(d, r);
  addActionSummary(d, r);
  if (!r.from_cloud) addScanPoses(d, r);
  addShifted(d, r);
  addMissing(d, r);
  addConfiguration(d, r);
  addUnexpected(d, r);
  addNotEnoughData(d, r);
  if (r.have_truth) {
    addClassification(d, r);
    addFindingsAgainstTruth(d, r);
  }
  addDensity(d, r);
  addPictures(d, r);
  addSeries(d, r);
  addTiming(d, r);
  return d;
}

void writeCheckReport(const CheckJobResult& r, const std::string& dir) {
  drawErrorMap(dir + "/map_errors.png", r);
  drawErrorScatter(dir + "/error_scatter.png", r);
  drawDensity(dir + "/density.png", r);
  if (r.havePercentiles()) drawPercentiles(dir + "/percentiles.png", r.series);
  io::writeFileAtomic(dir + "/objects.csv", objectsCsv(r));
  writeCandidates(r, dir + "/candidates");
  const doc::Document d = reportDocument(r);
  io::writeFileAtomic(dir + "/report.md", doc::toMarkdown(d));
  io::writeFileAtomic(dir + "/report.html",
                      doc::toHtml(d, [&dir](const std::string& file) { return io::readFile(dir + "/" + file); }));
  io::writeFileAtomic(dir + "/summary.json", summaryJson(r).dump(2) + "\n");
}

}  // namespace ess::checkjob
