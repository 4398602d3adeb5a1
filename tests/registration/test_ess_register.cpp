// End-to-end tests of ess-register on the cell world: scans whose poses are off, registered;
// the report's files; bad input.
#include "sim_scans.hpp"

#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/world/scene.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

namespace fs = std::filesystem;
using ess::test::runTool;
using ess::test::TempDir;

namespace {
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// The scan as the scanner delivers it (docs/scan-format.md): the direction set's grid, NaN where
// no return, the estimated pose.
ess::io::Scan gridOf(const ess::test::SimScan& s, const ess::sim::ScanSpec& spec) {
  ess::io::Scan g;
  g.cols = static_cast<std::size_t>(std::lround(spec.model.h_fov_deg / spec.model.h_res_deg));
  g.rows = s.num_rays / g.cols;
  EXPECT_EQ(g.rows * g.cols, s.num_rays);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  g.points.assign(s.num_rays, Eigen::Vector3f(nan, nan, nan));
  g.intensity.assign(s.num_rays, 0);
  for (std::size_t i = 0; i < s.points_scanner.size(); ++i) {
    g.points[s.ray_index[i]] = s.points_scanner[i];
    g.intensity[s.ray_index[i]] = 100;
  }
  g.pose = s.estimate;
  g.pose_kind = ess::io::PoseKind::Estimated;
  g.meta = {{"sensor", "terrestrial"}, {"h_res_deg", "0.3"}, {"v_res_deg", "0.3"}};
  g.layout = {-0.5 * spec.model.h_fov_deg, spec.model.h_res_deg, spec.model.polarRangeDeg().first, spec.model.v_res_deg};
  return g;
}

// A run directory of 4 terrestrial scans (0.3 deg) of the cell world, each written at its
// estimated pose (off by the errors); returns the true poses by file name.
std::map<std::string, Eigen::Isometry3d> makeRun(const TempDir& t) {
  const auto w = ess::io::loadWorld(src("datasets/worlds/cell"));
  const auto truth = ess::world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto mesh = ess::sim::MeshScene::fromScene(truth);
  const auto spec = ess::sim::ScanSpec::terrestrial(0.3, 1.0);
  fs::create_directories(t / "run/scans");
  const std::vector<Eigen::Vector2d> sps = {{-5.95, -4.45}, {5.5, -4.3}, {5.5, 4.0}, {-2.2, 0.0}};
  ess::Rng rng(77);
  std::map<std::string, Eigen::Isometry3d> poses;
  for (std::size_t k = 0; k < sps.size(); ++k) {
    const auto pose = spec.sensorPose(sps[k].x(), sps[k].y(), 0.5 * static_cast<double>(k));
    const auto s = ess::test::simulate(mesh, spec, pose, ess::test::disturb(pose, {}, rng), 40 + k, "");
    const std::string name = "scan_0" + std::to_string(k + 1) + ".pcd";
    const auto g = gridOf(s, spec);
    ess::io::writeScan(t / ("run/scans/" + name), g);
    ess::io::ScanTruth truth_file;
    truth_file.rows = g.rows;
    truth_file.cols = g.cols;
    truth_file.pose = pose;
    truth_file.labels.assign(g.rows * g.cols, ess::io::kNoReturnLabel);
    ess::io::writeScanTruth(ess::io::truthPathOf(t / ("run/scans/" + name)), truth_file);
    poses[name] = pose;
  }
  return poses;
}

std::vector<std::vector<std::string>> csv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  for (std::string l; std::getline(in, l);) {
    std::vector<std::string> f;
    std::stringstream ss(l);
    for (std::string w; std::getline(ss, w, ',');) f.push_back(w);
    rows.push_back(f);
  }
  return rows;
}
}  // namespace

TEST(EssRegister, HelpUsageAndParams) {
  TempDir t;
  const auto h = runTool("ess-register", "--help", t);
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("usage: ess-register"), std::string::npos);
  EXPECT_EQ(runTool("ess-register", "", t).status, 2);
  EXPECT_EQ(runTool("ess-register", "x --out y", t).status, 2);  // no --prior
  const auto p = runTool("ess-register", "--print-params --params " + src("params/register.ini"), t);
  EXPECT_EQ(p.status, 0) << p.err;
  EXPECT_NE(p.out.find("[registration]"), std::string::npos);
}

// ess::io::useHugePageMalloc re-executes the tool once (where THP is "madvise"): the same
// arguments reach it, and its output is what it is with the re-exec turned off.
TEST(EssRegister, TheHugePageReExecKeepsArgumentsAndOutput) {
  TempDir t;
  const std::string args = "--print-params --params " + src("params/register.ini");
  const auto with = runTool("ess-register", args, t);
  setenv("ESS_HUGEPAGES", "0", 1);
  const auto without = runTool("ess-register", args, t);
  unsetenv("ESS_HUGEPAGES");
  EXPECT_EQ(with.status, 0) << with.err;
  EXPECT_EQ(with.out, without.out);
  EXPECT_NE(with.out.find("max_source_points"), std::string::npos);
}

TEST(EssRegister, CellWorldEndToEnd) {
  TempDir t;
  const auto truth = makeRun(t);
  const std::string out = t / "reg";
  const auto r = runTool("ess-register", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --params " +
                                             src("params/register.ini") + " --out " + out,
                         t);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"poses.csv", "report.md", "report.html", "links.png", "summary.json"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const auto rows = csv(out + "/poses.csv");
  ASSERT_EQ(rows.size(), truth.size() + 1);
  EXPECT_EQ(ess::io::readFile(out + "/poses.csv").substr(0, 36), "scan,status,x_m,y_m,z_m,qw,qx,qy,qz\n");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 9u);
    ASSERT_TRUE(truth.count(rows[i][0])) << rows[i][0];
    EXPECT_EQ(rows[i][1], "registered");
    const Eigen::Vector3d t_reg(std::stod(rows[i][2]), std::stod(rows[i][3]), std::stod(rows[i][4]));
    const Eigen::Quaterniond q(std::stod(rows[i][5]), std::stod(rows[i][6]), std::stod(rows[i][7]), std::stod(rows[i][8]));
    const auto& T = truth.at(rows[i][0]);
    EXPECT_LT((t_reg - T.translation()).norm(), 0.002) << rows[i][0];
    EXPECT_LT(Eigen::AngleAxisd(q.toRotationMatrix() * T.rotation().transpose()).angle() * 180 / M_PI, 0.01);
  }
  const std::string md = ess::io::readFile(out + "/report.md");
  for (const char* s : {"## Warnings", "## Links", "## Scans", "scan_01.pcd", "4 estimated", "overlap %", "residual mm", "correction mm"})
    EXPECT_NE(md.find(s), std::string::npos) << s;
  const std::string html = ess::io::readFile(out + "/report.html");
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(html.find("<table>"), std::string::npos);
  const auto s = ess::Json::parse(ess::io::readFile(out + "/summary.json"));
  for (const char* k : {"registration.scans", "registration.registered", "registration.links", "registration.links_ok",
                        "registration.seconds", "registration.anchor_residual_m"})
    EXPECT_NE(ess::jsonFind(s, k), nullptr) << k;
  EXPECT_EQ(ess::jsonFind(s, "registration.registered")->get<int>(), 4);
  // An existing output is kept without --force.
  EXPECT_NE(runTool("ess-register", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --out " + out, t).status, 0);
  // Into the mission directory, where ess-check looks for it; never over the scans. With the
  // evaluation against the truth files: the same poses (the registration never reads them).
  ess::test::writeText(t / "summary.json", "{\n  \"other.key\": 1\n}\n");
  const auto m = runTool("ess-register", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --out " +
                                             (t / "run/registration") + " --evaluate-truth --summary " + (t / "summary.json"),
                         t);
  EXPECT_EQ(m.status, 0) << m.err;
  EXPECT_EQ(ess::io::readFile(t / "run/registration/poses.csv"), ess::io::readFile(out + "/poses.csv"));
  const auto merged = ess::Json::parse(ess::io::readFile(t / "summary.json"));
  EXPECT_NE(ess::jsonFind(merged, "other.key"), nullptr);
  ASSERT_NE(ess::jsonFind(merged, "registration.pose_error_mm_max"), nullptr);
  EXPECT_LT(ess::jsonFind(merged, "registration.pose_error_mm_max")->get<double>(), 2.0);
  EXPECT_GT(ess::jsonFind(merged, "registration.estimated_pose_error_mm_median")->get<double>(), 20.0);
  EXPECT_EQ(ess::jsonFind(s, "registration.pose_error_mm_max"), nullptr);  // not without --evaluate-truth
  EXPECT_EQ(runTool("ess-register", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --out " + (t / "run/scans") + " --force", t).status, 1);
  EXPECT_TRUE(fs::is_regular_file(t / "run/scans/scan_01.pcd"));
  // --export-ply: the hall-frame points for viewers, at the registered poses now beside the scans.
  const auto e = runTool("ess-register", (t / "run") + " --export-ply " + (t / "ply"), t);
  ASSERT_EQ(e.status, 0) << e.err;
  const auto reg = ess::io::readScanPoses(t / "run/registration/poses.csv");
  for (const auto& row : reg) {
    const std::string ply = ess::io::readFile(t / ("ply/" + fs::path(row.scan).replace_extension(".ply").string()));
    const auto want = ess::io::readScanPoints(t / ("run/scans/" + row.scan), {}, &row.pose).points;
    const std::string count = "element vertex " + std::to_string(want.size()) + "\n";
    ASSERT_NE(ply.find(count), std::string::npos) << row.scan;
    const std::size_t data = ply.find("end_header\n") + 11;
    ASSERT_EQ(ply.size() - data, 13 * want.size());
    Eigen::Vector3f first;
    std::memcpy(first.data(), ply.data() + data, 12);
    EXPECT_EQ(first, want[0]) << row.scan;
    EXPECT_GT((first - ess::io::readScanPoints(t / ("run/scans/" + row.scan)).points[0]).norm(), 1e-3f);  // not the file's pose
  }
  EXPECT_EQ(runTool("ess-register", (t / "run") + " --export-ply " + (t / "ply"), t).status, 1);  // exists: --force
}

TEST(EssRegister, BadScanIsAnErrorNamingTheFileAndWritesNothing) {
  TempDir t;
  fs::create_directories(t / "run/scans");
  ess::test::writeText(t / "run/scans/scan_01.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nWIDTH 3\n");
  const std::string out = t / "reg";
  const auto r = runTool("ess-register", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --out " + out, t);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scan_01.pcd"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // No scan at all.
  fs::remove(t / "run/scans/scan_01.pcd");
  const auto e = runTool("ess-register", (t / "run") + " --prior " + src("datasets/worlds/cell") + " --out " + out, t);
  EXPECT_EQ(e.status, 1);
  EXPECT_NE(e.err.find("no scan"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(out));
}
