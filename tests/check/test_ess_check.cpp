// End-to-end tests of ess-check on the cell world: simulated scans of a disturbed copy, bad inputs.
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/scene.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using ess::test::runTool;
using ess::test::TempDir;

namespace {
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// A run directory of terrestrial scans (0.25 deg) of the cell world with `moved` shifted by
// (dx, dy), and its ground_truth.csv.
void makeRun(const TempDir& t, const std::string& moved, double dx, double dy) {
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
  fs::create_directories(t / "run/scans");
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
    char name[32];
    std::snprintf(name, sizeof name, "run/scans/scan_%02d.ply", ++k);
    ess::io::legacy::writeScan(t / name, s.points_world, s.labels, pose);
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
  const std::string html = ess::io::readFile(out + "/report.html");
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  // Real HTML: no Markdown marks left, the tables as tables.
  for (const char* mark : {"**", "`", "|---", "!["}) EXPECT_EQ(html.find(mark), std::string::npos) << mark;
  EXPECT_NE(html.find("<td>car_body_holder</td>"), std::string::npos);
  EXPECT_EQ(countOf(html, "<table>"), countOf(html, "</table>"));
  const auto s = ess::Json::parse(ess::io::readFile(summary));
  EXPECT_NE(ess::jsonFind(s, "other.key"), nullptr);  // merged, not replaced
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
  // An empty cloud.
  fs::create_directories(t / "empty/scans");
  ess::io::legacy::writeScan(t / "empty/scans/scan_01.ply", {}, {}, Eigen::Isometry3d::Identity());
  r = runTool("ess-check", (t / "empty") + " --prior " + cell + " --out " + (t / "o2"), t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("no measured point"), std::string::npos) << r.err;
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
