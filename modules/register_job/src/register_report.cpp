// The registration's outputs as text: poses.csv, the report (one document model, Markdown and
// HTML), summary.json.
#include "ess/register_job/register_job.hpp"

#include "ess/check_job/document.hpp"
#include "ess/io/fs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

namespace ess::regjob {

namespace {

namespace doc = checkjob::doc;
using registration::LinkStatus;
using registration::ScanStatus;

std::string fmt(const char* f, double v) {
  char b[128];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
constexpr double kDeg = 180.0 / M_PI;

double yawOf(const Eigen::Isometry3d& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int countLinks(const registration::RegistrationResult& r, LinkStatus s) {
  return static_cast<int>(std::count_if(r.links.begin(), r.links.end(), [s](const auto& l) { return l.status == s; }));
}

doc::Document document(const RegisterJobResult& r) {
  const auto& R = r.result;
  doc::Document d;
  d.title = "Registration report";
  d.heading(1, {doc::text("Registration report")});
  d.paragraph({doc::text("Scans of "), doc::code(r.run_dir), doc::text(", anchored to the hall of the prior "),
               doc::code(r.prior_dir), doc::text(".")});
  d.paragraph({doc::strong(std::to_string(R.registered()) + " of " + std::to_string(R.scans.size()) + " scans registered"),
               doc::text("; " + std::to_string(R.links.size()) + " links: " + std::to_string(countLinks(R, LinkStatus::Ok)) +
                         " ok, " + std::to_string(countLinks(R, LinkStatus::Weak)) + " weak, " +
                         std::to_string(countLinks(R, LinkStatus::Failed)) + " failed, " +
                         std::to_string(countLinks(R, LinkStatus::Degenerate)) + " degenerate. Anchoring on the hall "
                         "shell (floor, walls, roof, pillars): " +
                         (R.anchor.ok ? std::to_string(R.anchor.inliers) + " inliers of " + std::to_string(R.anchor.points) +
                                            " points, residual " + fmt("%.2f mm", R.anchor.residual_rms_m * 1000) +
                                            ", block moved " + fmt("%.1f mm", R.anchor.correction_m * 1000) + " / " +
                                            fmt("%.3f deg", R.anchor.correction_rad * kDeg)
                                      : "failed (" + R.anchor.reason + ")") +
                         "; " + std::to_string(R.shell_factors) + " scans' own shell fits in the final graph. " +
                         fmt("%.1f s", r.timings.total_s) + " (reading " + fmt("%.1f s", r.timings.read_s) +
                         ", registration " + fmt("%.1f s", r.timings.register_s) + ").")});
  std::map<std::string, int> kinds;
  for (const auto& k : r.pose_kinds) ++kinds[k];
  std::string carried;
  for (const auto& [k, n] : kinds) carried += (carried.empty() ? "" : ", ") + std::to_string(n) + " " + k;
  d.paragraph({doc::text("Poses the scans carried: " + carried + " (the starting point; the registered poses are in "),
               doc::code("poses.csv"), doc::text(").")});
  d.heading(2, {doc::text("Warnings")});
  if (R.warnings.empty()) d.paragraph({doc::text("None: every link is ok and every scan is registered.")});
  for (const auto& w : R.warnings) d.paragraph({doc::text(w)});
  d.picture("links.png", "Links over the floor plan (green ok, orange weak, red failed, magenta degenerate; scans: "
                         "blue registered, red failed)");

  d.heading(2, {doc::text("Links")});
  doc::Table lt;
  for (const char* h : {"scan", "scan", "status", "overlap %", "residual mm", "inliers %", "correction mm",
                        "correction deg", "graph error mm", "reason"})
    lt.header.push_back({doc::text(h)});
  lt.right = {false, false, false, true, true, true, true, true, true, false};
  for (const auto& l : R.links)
    lt.rows.push_back({{doc::text(R.scans[l.from].name)}, {doc::text(R.scans[l.to].name)},
                       {l.status == LinkStatus::Ok ? doc::text("ok") : doc::strong(registration::toString(l.status))},
                       {doc::text(fmt("%.0f", l.overlap * 100))}, {doc::text(fmt("%.2f", l.residual_rms_m * 1000))},
                       {doc::text(fmt("%.0f", l.inlier_fraction * 100))}, {doc::text(fmt("%.1f", l.correction_m * 1000))},
                       {doc::text(fmt("%.3f", l.correction_rad * kDeg))},
                       {doc::text(l.in_graph ? fmt("%.2f", l.graph_error_m * 1000) : std::string("-"))},
                       {doc::text(l.reason)}});
  d.table(lt);

  d.heading(2, {doc::text("Scans")});
  doc::Table st;
  for (const char* h : {"scan", "status", "links", "correction mm", "correction deg", "x m", "y m", "z m", "yaw deg", "reason"})
    st.header.push_back({doc::text(h)});
  st.right = {false, false, true, true, true, true, true, true, true, false};
  for (const auto& s : R.scans)
    st.rows.push_back({{doc::text(s.name)},
                       {s.status == ScanStatus::Registered ? doc::text("registered") : doc::strong("failed")},
                       {doc::text(std::to_string(s.links))}, {doc::text(fmt("%.1f", s.correction_m * 1000))},
                       {doc::text(fmt("%.3f", s.correction_rad * kDeg))}, {doc::text(fmt("%.4f", s.pose.translation().x()))},
                       {doc::text(fmt("%.4f", s.pose.translation().y()))}, {doc::text(fmt("%.4f", s.pose.translation().z()))},
                       {doc::text(fmt("%.3f", yawOf(s.pose) * kDeg))}, {doc::text(s.reason)}});
  d.table(st);
  if (r.truth.done)
    d.paragraph({doc::strong("Against the simulator's truth (evaluation only): "),
                 doc::text("registered poses off by " + fmt("%.2f mm", r.truth.pose_error_m_median * 1000) + " (median), " +
                           fmt("%.2f mm", r.truth.pose_error_m_max * 1000) + " (max), yaw " +
                           fmt("%.4f deg", r.truth.yaw_error_rad_max * kDeg) + " (max); the poses the scans carried: " +
                           fmt("%.1f mm", r.truth.estimated_pose_error_m_median * 1000) + " (median).")});
  d.paragraph({doc::text("Correction: the registered pose against the estimated pose the scan carried. Graph error: how "
                         "far the optimised poses are from the link's own registration. Poses are scanner -> hall "
                         "(poses.csv); a failed scan is never merged.")});
  return d;
}

}  // namespace

std::string posesCsv(const RegisterJobResult& r) {
  std::string s = "scan,status,x_m,y_m,z_m,qw,qx,qy,qz\n";
  char b[512];
  for (const auto& sc : r.result.scans) {
    const Eigen::Quaterniond q(sc.pose.rotation());
    const auto& t = sc.pose.translation();
    std::snprintf(b, sizeof b, "%s,%s,%.6f,%.6f,%.6f,%.9f,%.9f,%.9f,%.9f\n", sc.name.c_str(), registration::toString(sc.status),
                  t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z());
    s += b;
  }
  return s;
}

std::string reportMarkdown(const RegisterJobResult& r) { return doc::toMarkdown(document(r)); }

std::string reportHtml(const RegisterJobResult& r, const std::string& links_png_path) {
  return doc::toHtml(document(r), [&](const std::string&) { return io::readFile(links_png_path); });
}

Json summaryJson(const RegisterJobResult& r) {
  const auto& R = r.result;
  Json j = Json::object();
  j["registration.scans"] = static_cast<unsigned long>(R.scans.size());
  j["registration.registered"] = static_cast<unsigned long>(R.registered());
  j["registration.failed"] = static_cast<unsigned long>(R.scans.size() - R.registered());
  j["registration.links"] = static_cast<unsigned long>(R.links.size());
  j["registration.links_ok"] = countLinks(R, LinkStatus::Ok);
  j["registration.links_weak"] = countLinks(R, LinkStatus::Weak);
  j["registration.links_failed"] = countLinks(R, LinkStatus::Failed);
  j["registration.links_degenerate"] = countLinks(R, LinkStatus::Degenerate);
  std::vector<double> res, corr;
  for (const auto& l : R.links)
    if (l.in_graph) res.push_back(l.residual_rms_m);
  double max_corr = 0;
  for (const auto& s : R.scans)
    if (s.status == ScanStatus::Registered) corr.push_back(s.correction_m), max_corr = std::max(max_corr, s.correction_m);
  j["registration.median_link_residual_m"] = median(res);
  j["registration.median_correction_m"] = median(corr);
  j["registration.max_correction_m"] = max_corr;
  j["registration.anchor_ok"] = R.anchor.ok;
  j["registration.anchor_inliers"] = static_cast<unsigned long>(R.anchor.inliers);
  j["registration.anchor_residual_m"] = R.anchor.residual_rms_m;
  j["registration.anchor_correction_m"] = R.anchor.correction_m;
  j["registration.warnings"] = static_cast<unsigned long>(R.warnings.size());
  j["registration.points_read"] = static_cast<unsigned long>(r.points_read);
  j["registration.seconds"] = r.timings.total_s;
  j["registration.read_s"] = r.timings.read_s;
  j["registration.register_s"] = r.timings.register_s;
  if (r.truth.done) {
    j["registration.truth_scans"] = static_cast<unsigned long>(r.truth.scans);
    j["registration.pose_error_mm_median"] = r.truth.pose_error_m_median * 1000;
    j["registration.pose_error_mm_max"] = r.truth.pose_error_m_max * 1000;
    j["registration.yaw_error_deg_max"] = r.truth.yaw_error_rad_max * kDeg;
    j["registration.angle_error_deg_max"] = r.truth.angle_error_rad_max * kDeg;
    j["registration.estimated_pose_error_mm_median"] = r.truth.estimated_pose_error_m_median * 1000;
  }
  return j;
}

}  // namespace ess::regjob
