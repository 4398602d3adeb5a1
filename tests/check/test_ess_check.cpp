// End-to-end tests of ess-check on the cell world: simulated scans of a disturbed copy, bad inputs.
#include "ess/common/json.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/io/world_io.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/scene.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using ess::test::runTool;
using ess::test::TempDir;

namespace {
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// A run directory of terrestrial scans (0.25 deg) of the cell world with `moved` shifted by
// (dx, dy), and its ground_truth.csv. The scans carry pose kind `kind` and the true pose moved by
// `pose_offset` (x, y in m, yaw in rad), the truth files beside them.
void makeRun(const TempDir& t, const std::string& moved, double dx, double dy,
             ess::io::PoseKind kind = ess::io::PoseKind::GroundTruth, const Eigen::Vector3d& pose_offset = Eigen::Vector3d::Zero(),
             const std::string& run = "run") {
  auto w = ess::io::loadWorld(src("datasets/worlds/cell"));
  std::ofstream gt(t / "ground_truth.csv");
  gt << "name,dx_m,dy_m,dz_m,dyaw_rad,shifted\n";
  bool found = false;
  for (auto& o : w.layout.objects) {
    const bool m = o.name == moved;
    found |= m;
    if (m) o.xyz += Eigen::Vector3d(dx, dy, 0);
    gt << o.name << "," << (m ? dx : 0.0) << "," << (m ? dy : 0.0) << ",0,0," << (m ? "yes" : "no") << "\n";
  }
  ASSERT_TRUE(found) << moved;
  const auto truth = ess::world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto mesh = ess::sim::MeshScene::fromScene(truth);
  const auto spec = ess::sim::ScanSpec::terrestrial(0.25, 1.0);
  fs::create_directories(t / (run + "/scans"));
  const std::vector<Eigen::Vector2d> sps = {{-5.95, -4.45}, {5.5, -4.3}, {5.5, 4.0}, {-5.5, 3.5}, {-2.5, -2.8}, {2.8, 2.4}};
  int k = 0;
  for (const auto& sp : sps) {
    bool free = true;
    for (const auto& o : truth.objects) {
      const auto [lo, hi] = ess::world::polygonBounds(o.footprint);
      free &= !(sp.x() > lo.x() - 0.5 && sp.x() < hi.x() + 0.5 && sp.y() > lo.y() - 0.5 && sp.y() < hi.y() + 0.5);
    }
    if (!free) continue;
    const auto pose = spec.sensorPose(sp.x(), sp.y());
    const auto s = ess::sim::simulateScan(mesh, spec, pose, 100 + static_cast<std::uint64_t>(k));
    char name[64];
    std::snprintf(name, sizeof name, "/scans/scan_%02d.pcd", ++k);
    auto a = ess::nodes::toAcquiredScan(s, spec);
    a.scan.pose = pose;
    a.scan.pose.linear() = Eigen::AngleAxisd(pose_offset.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
    a.scan.pose.translation() += Eigen::Vector3d(pose_offset.x(), pose_offset.y(), 0);
    a.scan.pose_kind = kind;
    ess::io::writeScan(t / (run + name), a.scan);
    ess::io::writeScanTruth(ess::io::truthPathOf(t / (run + name)), a.truth);
  }
  ASSERT_GE(k, 3);
}
int countOf(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

// The objects.csv row of `name`, split at commas.
std::vector<std::string> csvRow(const std::string& path, const std::string& name) {
  std::ifstream in(path);
  for (std::string l; std::getline(in, l);) {
    if (l.rfind(name + ",", 0) != 0) continue;
    std::vector<std::string> f;
    std::stringstream ss(l);
    for (std::string w; std::getline(ss, w, ',');) f.push_back(w);
    return f;
  }
  return {};
}
}  // namespace

TEST(EssCheck, HelpAndUsage) {
  TempDir t;
  const auto h = runTool("ess-check", "--help", t);
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("usage: ess-check"), std::string::npos);
  EXPECT_EQ(runTool("ess-check", "", t).status, 2);
  EXPECT_EQ(runTool("ess-check", "x --out y", t).status, 2);  // no --prior
  EXPECT_EQ(runTool("ess-check", "x --prior y --out z --bogus 1", t).status, 2);
}

TEST(EssCheck, CellWorldEndToEnd) {
  TempDir t;
  makeRun(t, "car_body_holder", 0.08, -0.05);
  const std::string out = t / "report", summary = t / "summary.json";
  ess::test::writeText(summary, "{\n  \"other.key\": 1\n}\n");
  const auto r = runTool("ess-check", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --truth " +
                                          (t / "ground_truth.csv") + " --params " + src("params/check.ini") +
                                          " --out " + out + " --summary " + summary,
                         t);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"report.md", "report.html", "objects.csv", "map_errors.png", "error_scatter.png", "density.png",
                        "summary.json"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const std::string md = ess::io::readFile(out + "/report.md");
  // The report opens with the shifted objects: the moved one, with its offsets.
  const auto first = md.find("## Shifted objects"), next = md.find("## ", first + 3);
  ASSERT_NE(first, std::string::npos);
  const std::string section = md.substr(first, next - first);
  EXPECT_NE(section.find("| car_body_holder |"), std::string::npos) << section;
  EXPECT_NE(section.find("+0.080"), std::string::npos) << section;
  EXPECT_NE(section.find("-0.050"), std::string::npos) << section;
  EXPECT_NE(md.find("TN FP / FN TP"), std::string::npos);
  // These scans carry the simulator's pose, flagged ground_truth (as ess-leica's): accepted, with a note.
  EXPECT_NE(md.find("simulator's ground-truth pose"), std::string::npos);
  const std::string html = ess::io::readFile(out + "/report.html");
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  // Real HTML: no Markdown marks left, the tables as tables.
  for (const char* mark : {"**", "`", "|---", "!["}) EXPECT_EQ(html.find(mark), std::string::npos) << mark;
  EXPECT_NE(html.find("<td>car_body_holder</td>"), std::string::npos);
  EXPECT_EQ(countOf(html, "<table>"), countOf(html, "</table>"));
  const auto s = ess::Json::parse(ess::io::readFile(summary));
  EXPECT_NE(ess::jsonFind(s, "other.key"), nullptr);  // merged, not replaced
  EXPECT_EQ(s.at("check.scan_poses").get<std::string>(), "ground_truth");
  for (const char* k : {"check.accuracy@0.005", "check.accuracy@0.01", "check.accuracy@0.02", "check.accuracy@0.05",
                        "check.sensitivity@0.02", "check.median_xy_error_m", "check.p90_xy_error_m", "check.not_enough_data"})
    EXPECT_NE(ess::jsonFind(s, k), nullptr) << k;
  EXPECT_EQ(s.at("check.sensitivity@0.02").get<double>(), 1.0);
  EXPECT_GE(s.at("check.accuracy@0.02").get<double>(), 0.9);
  EXPECT_LT(s.at("check.median_xy_error_m").get<double>(), 0.003);
  // objects.csv: a header and one row per object.
  std::ifstream in(out + "/objects.csv");
  int rows = 0;
  for (std::string l; std::getline(in, l);) ++rows;
  EXPECT_EQ(rows, 1 + 28);
  // An existing report is not overwritten without --force.
  const auto again = runTool("ess-check", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --out " + out, t);
  EXPECT_EQ(again.status, 1);
  // The first-k-scan series adds the percentiles picture.
  const auto series = runTool("ess-check", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --truth " +
                                               (t / "ground_truth.csv") + " --sp-series 2 --out " + (t / "series"), t);
  ASSERT_EQ(series.status, 0) << series.err;
  EXPECT_TRUE(fs::is_regular_file(t / "series/percentiles.png"));
}

TEST(EssCheck, BadInputsGiveClearErrorsAndNoOutput) {
  TempDir t;
  const std::string cell = src("datasets/worlds/cell");
  // A scan file that does not parse.
  fs::create_directories(t / "bad/scans");
  ess::test::writeText(t / "bad/scans/scan_01.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
                                                     "property float y\nproperty float z\nend_header\nshort");
  auto r = runTool("ess-check", (t / "bad") + " --prior " + cell + " --out " + (t / "o1"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scan_01.ply"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o1"));
  ess::test::writeText(t / "bad/scans/scan_01.ply", "not a ply at all\n");
  r = runTool("ess-check", (t / "bad") + " --prior " + cell + " --out " + (t / "o1"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scan_01.ply"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o1"));
  EXPECT_NE(r.err.find("earlier ESS"), std::string::npos) << r.err;  // a .ply: a world-frame scan of before
  // A scan with no point near any object (one return 500 m away).
  fs::create_directories(t / "empty/scans");
  {
    ess::io::Scan far;
    far.rows = 1;
    far.cols = 2;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    far.points = {{500, 0, 0}, {nan, nan, nan}};
    far.layout = {0.0, 1.0, 90.0, 1.0};  // cell 0: the horizon at azimuth 0 (+x)
    far.pose_kind = ess::io::PoseKind::GroundTruth;
    ess::io::writeScan(t / "empty/scans/scan_01.pcd", far);
  }
  r = runTool("ess-check", (t / "empty") + " --prior " + cell + " --out " + (t / "o2"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("no measured point"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o2"));
  // An empty scan: no cell with a return.
  fs::create_directories(t / "nothing/scans");
  {
    std::string pcd = "# ess pose_kind ground_truth\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\n"
                      "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n";
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int k = 0; k < 6; ++k) pcd.append(reinterpret_cast<const char*>(&nan), 4);
    ess::test::writeText(t / "nothing/scans/scan_01.pcd", pcd);
  }
  r = runTool("ess-check", (t / "nothing") + " --prior " + cell + " --out " + (t / "o2"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scan_01.pcd"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("empty scan"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o2"));
  // No scans at all.
  fs::create_directories(t / "none");
  r = runTool("ess-check", (t / "none") + " --prior " + cell + " --out " + (t / "o3"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("no scans"), std::string::npos) << r.err;
  // A layout naming a missing template.
  fs::copy(cell, t / "world", fs::copy_options::recursive);
  {
    std::ofstream l(t / "world/layout.tsv", std::ios::app);
    l << "ghost\t1\t1\t0\t0\t0\t0\tno_such_template\n";
  }
  r = runTool("ess-check", (t / "empty") + " --prior " + (t / "world") + " --out " + (t / "o4"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("layout.tsv:30"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o4"));
  // A bad ground-truth row.
  ess::test::writeText(t / "gt.csv", "name,dx_m,dy_m,dz_m,dyaw_rad,shifted\nbarrel,abc,0,0,0,no\n");
  r = runTool("ess-check", (t / "empty") + " --prior " + cell + " --truth " + (t / "gt.csv") + " --out " + (t / "o5"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("gt.csv:2: column dx_m"), std::string::npos) << r.err;
  // A bad parameter.
  ess::test::writeText(t / "p.ini", "[check]\nvoxel_m = fast\n");
  r = runTool("ess-check", (t / "empty") + " --prior " + cell + " --params " + (t / "p.ini") + " --out " + (t / "o6"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("voxel_m"), std::string::npos) << r.err;
}

// Sec. 4.1.2: with the truth, the density is computed on the test model (the objects at their true
// poses), so a shifted object is judged where it stands, not undercovered at its prior place;
// without the truth (the field case) the prior is the model. The pose estimate is the same.
TEST(EssCheck, DensityOfAShiftedObjectIsJudgedAtItsTruePose) {
  TempDir t;
  makeRun(t, "table", -0.7, 0.0);  // beyond the crop margin: its points lie outside the prior's region
  const std::string cell = src("datasets/worlds/cell");
  const auto with = runTool("ess-check", (t / "run") + " --prior " + cell + " --truth " + (t / "ground_truth.csv") +
                                             " --out " + (t / "with"), t);
  ASSERT_EQ(with.status, 0) << with.err;
  const auto without = runTool("ess-check", (t / "run") + " --prior " + cell + " --out " + (t / "without"), t);
  ASSERT_EQ(without.status, 0) << without.err;
  const auto sw = ess::Json::parse(ess::io::readFile(t / "with/summary.json"));
  const auto so = ess::Json::parse(ess::io::readFile(t / "without/summary.json"));
  EXPECT_EQ(sw.at("check.density_model").get<std::string>(), "truth");
  EXPECT_EQ(so.at("check.density_model").get<std::string>(), "prior");
  const auto rw = csvRow(t / "with/objects.csv", "table"), ro = csvRow(t / "without/objects.csv", "table");
  ASSERT_GE(rw.size(), 22u);
  ASSERT_GE(ro.size(), 22u);
  const double median_true = std::stod(rw[20]), median_prior = std::stod(ro[20]);
  const double within_true = std::stod(rw[21]), within_prior = std::stod(ro[21]);
  // At its prior pose the table looks unseen (capped distances); at its true pose it is covered
  // like the other objects of this sparse run (0.25-deg scans: medians 2-7 cm, 4-28 % within 1 cm).
  EXPECT_GE(median_prior, 0.09);
  EXPECT_LT(median_true, 0.7 * median_prior);
  EXPECT_GT(within_true, 1.8 * within_prior);
  EXPECT_EQ(sw.at("check.density_shifted_objects").get<double>(), 1);
  EXPECT_NEAR(sw.at("check.density_shifted_median_m").get<double>(), median_true, 1e-6);
  // The estimate never reads the truth: the same offsets with and without it.
  for (std::size_t k : {5u, 6u, 10u}) EXPECT_EQ(rw[k], ro[k]) << "column " << k;
  EXPECT_NE(ess::io::readFile(t / "with/report.md").find("Density model: **truth**"), std::string::npos);
}

// Issue #13 item 4: the check places scans at their REGISTERED poses (registration/poses.csv),
// leaves failed ones out, refuses unregistered estimated poses unless told, and never reads the
// truth files beside the scans.
TEST(EssCheck, RegisteredPosesEstimatedPosesAndFailedScans) {
  TempDir t;
  // Estimated poses 6 cm and 0.5 deg off: without registration the moved object is mis-measured.
  makeRun(t, "car_body_holder", 0.08, -0.05, ess::io::PoseKind::Estimated, Eigen::Vector3d(0.06, -0.04, 0.5 * M_PI / 180));
  const std::string cell = src("datasets/worlds/cell");
  const std::string gt = " --truth " + (t / "ground_truth.csv");
  // The truth files are never read: garbage in them changes nothing.
  for (const auto& e : fs::directory_iterator(t / "run/scans"))
    if (e.path().extension() == ".truth") ess::test::writeText(e.path().string(), "not a truth file");
  // Unregistered estimated poses: refused, naming what to do; nothing written.
  auto r = runTool("ess-check", (t / "run") + " --prior " + cell + gt + " --out " + (t / "o1"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("unregistered estimated pose"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--use-estimated-poses"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o1"));
  // With --use-estimated-poses: checked, and the report says so first.
  r = runTool("ess-check", (t / "run") + " --prior " + cell + gt + " --use-estimated-poses --out " + (t / "est"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string md = ess::io::readFile(t / "est/report.md");
  EXPECT_NE(md.find("UNREGISTERED estimated poses"), std::string::npos);
  EXPECT_LT(md.find("UNREGISTERED"), md.find("## Shifted objects"));
  const auto se = ess::Json::parse(ess::io::readFile(t / "est/summary.json"));
  EXPECT_EQ(se.at("check.scan_poses").get<std::string>(), "estimated");
  EXPECT_GT(se.at("check.median_xy_error_m").get<double>(), 0.01);  // what unregistered poses cost
  // Registered poses (here the true ones) from <run>/registration/poses.csv; scan_02 failed.
  std::vector<ess::io::ScanPoseRow> rows;
  int n = 0;
  for (const auto& e : fs::directory_iterator(t / "run/scans")) n += e.path().extension() == ".pcd";
  const auto w = ess::io::loadWorld(cell);
  for (int k = 1; k <= n; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "scan_%02d.pcd", k);
    ess::io::ScanPoseRow row;
    row.scan = name;
    row.registered = k != 2;
    const auto h = ess::io::readScanHeader(t / ("run/scans/" + row.scan));
    row.pose = h.pose;  // undo the offset makeRun applied: the true pose
    row.pose.translation() -= Eigen::Vector3d(0.06, -0.04, 0);
    row.pose.linear() = Eigen::AngleAxisd(-0.5 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix() * h.pose.linear();
    rows.push_back(row);
  }
  fs::create_directories(t / "run/registration");
  ess::io::writeScanPoses(t / "run/registration/poses.csv", rows);
  r = runTool("ess-check", (t / "run") + " --prior " + cell + gt + " --out " + (t / "reg"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto sr = ess::Json::parse(ess::io::readFile(t / "reg/summary.json"));
  EXPECT_EQ(sr.at("check.scan_poses").get<std::string>(), "registered");
  EXPECT_EQ(sr.at("check.scans_left_out").get<double>(), 1);
  EXPECT_EQ(sr.at("check.scans").get<double>(), n - 1);
  EXPECT_LT(sr.at("check.median_xy_error_m").get<double>(), 0.003);
  EXPECT_EQ(sr.at("check.sensitivity@0.02").get<double>(), 1.0);
  const std::string rmd = ess::io::readFile(t / "reg/report.md");
  EXPECT_NE(rmd.find("left out: their registration failed (scan_02.pcd)"), std::string::npos) << rmd.substr(0, 1500);
  EXPECT_EQ(rmd.find("UNREGISTERED"), std::string::npos);
  // --poses FILE: a pose that is not a rotation, a NaN pose - errors naming the file and line.
  std::string csv = ess::io::readFile(t / "run/registration/poses.csv");
  const auto l2 = csv.find('\n') + 1;
  std::string bad = csv.substr(0, l2) + "scan_01.pcd,registered,1,2,1,2,0,0,0\n" + csv.substr(csv.find('\n', l2) + 1);
  ess::test::writeText(t / "rot.csv", bad);
  r = runTool("ess-check", (t / "run") + " --prior " + cell + " --poses " + (t / "rot.csv") + " --out " + (t / "o2"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("rot.csv:2: the quaternion is not a rotation"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o2"));
  bad = csv.substr(0, l2) + "scan_01.pcd,registered,nan,2,1,1,0,0,0\n" + csv.substr(csv.find('\n', l2) + 1);
  ess::test::writeText(t / "nan.csv", bad);
  r = runTool("ess-check", (t / "run") + " --prior " + cell + " --poses " + (t / "nan.csv") + " --out " + (t / "o2"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("nan.csv:2: x_m is not finite"), std::string::npos) << r.err;
  // A scan of another scanner among them: refused, naming it.
  {
    auto s = ess::io::readScan(t / "run/scans/scan_01.pcd");
    s.meta["h_res_deg"] = "0.1";
    s.pose_kind = ess::io::PoseKind::GroundTruth;
    ess::io::writeScan(t / "run/scans/scan_99.pcd", s);
  }
  r = runTool("ess-check", (t / "run") + " --prior " + cell + " --out " + (t / "o3"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scan_99.pcd"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("different scanners"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o3"));
  // A scan whose grid does not parse.
  fs::remove(t / "run/scans/scan_99.pcd");
  std::string text = ess::io::readFile(t / "run/scans/scan_03.pcd");
  text.replace(text.find("WIDTH "), 6, "WIDTH 1");
  ess::test::writeText(t / "run/scans/scan_03.pcd", text);
  r = runTool("ess-check", (t / "run") + " --prior " + cell + " --out " + (t / "o4"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scan_03.pcd"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o4"));
}

TEST(EssCheck, OnePointCloudInsteadOfScans) {
  // The scans merged into one hall-frame cloud (as the Naex baseline's map): --cloud finds the
  // moved object as the scans do; no rays are cast; RUN_DIRs and --cloud exclude each other.
  TempDir t;
  makeRun(t, "car_body_holder", 0.08, -0.05);
  ess::world::LabeledCloud cloud;
  for (const auto& e : fs::directory_iterator(t / "run/scans")) {
    if (e.path().extension() != ".pcd") continue;
    const auto sp = ess::io::readScanPoints(e.path().string());
    cloud.points.insert(cloud.points.end(), sp.points.begin(), sp.points.end());
  }
  cloud.labels.assign(cloud.points.size(), 7);  // labels are never read
  ess::io::writePcd(t / "map.pcd", cloud);
  const std::string args = " --prior " + src("datasets/worlds/cell") + " --truth " + (t / "ground_truth.csv");
  const auto r = runTool("ess-check", "--cloud " + (t / "map.pcd") + args + " --out " + (t / "c"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = ess::Json::parse(ess::io::readFile(t / "c/summary.json"));
  EXPECT_EQ(s.at("check.scan_poses").get<std::string>(), "cloud");
  EXPECT_EQ(s.at("check.rays_cast").get<double>(), 0.0);
  EXPECT_EQ(s.at("check.sensitivity@0.02").get<double>(), 1.0);
  EXPECT_GE(s.at("check.accuracy@0.02").get<double>(), 0.9);
  EXPECT_LT(s.at("check.median_xy_error_m").get<double>(), 0.003);
  const auto row = csvRow(t / "c/objects.csv", "car_body_holder");
  ASSERT_GT(row.size(), 7u);
  EXPECT_NEAR(std::stod(row[5]), 0.08, 0.01);
  EXPECT_NEAR(std::stod(row[6]), -0.05, 0.01);
  EXPECT_NE(ess::io::readFile(t / "c/report.md").find("one point cloud"), std::string::npos);
  EXPECT_EQ(runTool("ess-check", (t / "run") + " --cloud " + (t / "map.pcd") + args + " --out " + (t / "d"), t).status, 2);
  EXPECT_EQ(runTool("ess-check", "--cloud " + (t / "nope.pcd") + args + " --out " + (t / "e"), t).status, 1);
  EXPECT_FALSE(fs::exists(t / "d"));
  EXPECT_FALSE(fs::exists(t / "e"));
}
