// End-to-end tests of ess-offline (one mission without the robot, Sec. 4.2) on the cell world.
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/io/scan_io.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include <csignal>

namespace fs = std::filesystem;
using ess::test::runTool;
using ess::test::TempDir;

namespace {
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// params/ess.ini with keys overridden (quick runs: a coarse terrestrial scanner). The keys are
// [offline]'s, except terrestrial_res_deg (both resolutions of [scanner.terrestrial]) and those
// named "section/key".
std::string params(const TempDir& t, const std::vector<std::pair<std::string, std::string>>& kv, const std::string& name) {
  std::vector<std::tuple<std::string, std::string, std::string>> o;
  for (const auto& [k, v] : kv) {
    if (k == "terrestrial_res_deg") {
      o.emplace_back("scanner.terrestrial", "h_res_deg", v);
      o.emplace_back("scanner.terrestrial", "v_res_deg", v);
    } else if (k.find('/') != std::string::npos) {
      o.emplace_back(k.substr(0, k.find('/')), k.substr(k.find('/') + 1), v);
    } else {
      o.emplace_back("offline", k, v);
    }
  }
  std::stable_sort(o.begin(), o.end(), [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });
  return ess::test::paramsOverriding(src("params/ess.ini"), t.str(), name, o);
}

std::vector<std::vector<std::string>> csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cols;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cols.push_back(c);
    rows.push_back(cols);
  }
  return rows;
}

const std::vector<std::pair<std::string, std::string>> kQuick = {
    {"terrestrial_res_deg", "0.5"}, {"total_scans", "8"}, {"pk_sps", "4"}};
}  // namespace

TEST(EssOffline, MissionOnTheCellWorldWritesEverything) {
  TempDir t;
  ASSERT_EQ(runTool("ess-world", "disturb " + src("datasets/worlds/cell") + " --preset nine --out " + (t / "truth"), t).status, 0);
  const std::string out = t / "run";
  const auto r = runTool("ess-offline", src("datasets/worlds/cell") + " " + (t / "truth") + " --params " + params(t, kQuick, "p.ini") +
                                            " --out " + out, t);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"sps.csv", "metrics.csv", "dynamic.bt", "static.bt", "terrestrial.bt", "mission_path.png",
                        "coverage.png", "summary.json", "offline.log", "scans/scan_01.pcd", "scans/scan_08.pcd", "scans/scan_01.truth", "scans/scan_08.truth"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const auto s = ess::Json::parse(ess::io::readFile(out + "/summary.json"));
  EXPECT_EQ(s.at("nbs.num_scans").get<double>(), 8);
  EXPECT_GT(s.at("nbs.path_length_m").get<double>(), 10);
  EXPECT_GT(s.at("coverage.S_M_terrestrial").get<double>(), 0.2);
  EXPECT_LE(s.at("coverage.S_M_terrestrial").get<double>(), 1.0);
  EXPECT_GT(s.at("coverage.S_M_lidar").get<double>(), 0.1);
  EXPECT_NE(ess::jsonFind(s, "nbs.mean_decision_s"), nullptr);
  // 4 PK SPs, then NBS; the coverage never drops from scan to scan for the terrestrial model.
  const auto sps = ess::io::readSpsCsv(out + "/sps.csv");
  ASSERT_EQ(sps.size(), 8u);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(sps[k].phase, "pk");
  EXPECT_EQ(sps[4].phase, "nbs");
  EXPECT_EQ(sps[0].scan_file, "scans/scan_01.pcd");
  const auto m = csv(out + "/metrics.csv");
  ASSERT_EQ(m.size(), 9u);
  for (std::size_t k = 2; k < m.size(); ++k) EXPECT_GE(std::stod(m[k][2]) + 1e-9, std::stod(m[k - 1][2])) << k;
  // The terms of S_M terrestrial (eq. 3.8) are written beside it: (H_o - M_f) / G_o.
  ASSERT_EQ(m[0].size(), 10u);
  EXPECT_EQ(m[0][7], "H_o_terrestrial");
  for (std::size_t k = 1; k < m.size(); ++k) {
    const double H_o = std::stod(m[k][7]), M_f = std::stod(m[k][8]), G_o = std::stod(m[k][9]);
    EXPECT_GT(G_o, H_o) << k;
    EXPECT_NEAR(std::stod(m[k][2]), (H_o - M_f) / G_o, 1e-6) << k;
  }
  // A saved scan: the grid in the scanner frame with the ESTIMATED pose (the default pose-error
  // model: x-y sigma 3 cm, yaw 0.5 deg), the exact pose only in its truth file.
  const auto scan = ess::io::readScan(out + "/scans/scan_01.pcd");
  EXPECT_GT(scan.returns(), 10000u);
  EXPECT_EQ(scan.cols, 720u);  // 360 deg at 0.5
  EXPECT_EQ(scan.pose_kind, ess::io::PoseKind::Estimated);
  EXPECT_EQ(scan.meta.at("sensor"), "terrestrial");
  const auto truth = ess::io::readScanTruth(out + "/scans/scan_01.truth");
  EXPECT_NEAR(truth.pose.translation().z(), 1.0, 1e-9);
  EXPECT_NEAR(truth.pose.translation().x(), -5.95, 1e-6);
  EXPECT_EQ(truth.rows, scan.rows);
  const Eigen::Vector3d err = scan.pose.translation() - truth.pose.translation();
  EXPECT_GT(err.head<2>().norm(), 1e-4);  // disturbed ...
  EXPECT_LT(err.head<2>().norm(), 0.15);  // ... by centimetres
  EXPECT_LT(std::abs(err.z()), 0.05);
  // Points in the scanner frame: near the origin, not near the scanner's place in the hall.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < scan.points.size(); ++i)
    if (scan.hasReturn(i)) {
      mean += scan.points[i].cast<double>();
      ++n;
      ASSERT_NE(truth.labels[i], ess::io::kNoReturnLabel) << i;
    } else {
      ASSERT_EQ(truth.labels[i], ess::io::kNoReturnLabel) << i;
    }
  mean /= static_cast<double>(n);
  EXPECT_LT((truth.pose * mean - truth.pose.translation()).norm(), 6.0);
}

TEST(EssOffline, PoseErrorModelDisturbsOnlyTheWrittenPose) {
  // The same mission with the pose error off: the same scan grid, and the pose written is the truth.
  TempDir t;
  const std::string w = src("datasets/worlds/cell");
  auto quick = kQuick;
  quick[1] = {"total_scans", "2"};
  quick[2] = {"pk_sps", "2"};
  auto exact = quick;
  for (const char* k : {"pose_error_xy_m", "pose_error_z_m", "pose_error_yaw_deg", "pose_error_rollpitch_deg"})
    exact.push_back({k, "0"});
  const std::string pd = params(t, quick, "d.ini"), pz = params(t, exact, "z.ini");
  ASSERT_EQ(runTool("ess-offline", w + " " + w + " --params " + pd + " --out " + (t / "d"), t).status, 0);
  ASSERT_EQ(runTool("ess-offline", w + " " + w + " --params " + pz + " --out " + (t / "z"), t).status, 0);
  for (const char* n : {"/scans/scan_01", "/scans/scan_02"}) {
    const auto d = ess::io::readScan(t / "d" + n + ".pcd"), z = ess::io::readScan(t / "z" + n + ".pcd");
    const auto truth = ess::io::readScanTruth(t / "d" + n + ".truth");
    EXPECT_EQ(d.points.size(), z.points.size());
    for (std::size_t i = 0; i < d.points.size(); i += 97)
      if (d.hasReturn(i)) {
        EXPECT_EQ(d.points[i], z.points[i]) << i;
      }
    EXPECT_TRUE(z.pose.isApprox(truth.pose, 1e-9)) << n;
    EXPECT_FALSE(d.pose.isApprox(truth.pose, 1e-6)) << n;
    const double yaw_err = std::abs(Eigen::AngleAxisd(d.pose.linear() * truth.pose.linear().transpose()).angle());
    EXPECT_GT(yaw_err, 1e-6);
    EXPECT_LT(yaw_err, 4 * 0.5 * M_PI / 180.0);
    EXPECT_EQ(ess::io::readFile(t / "d" + n + ".truth"), ess::io::readFile(t / "z" + n + ".truth"));
  }
}

TEST(EssOffline, PriorKnowledgeExpeditesCoverage) {
  // Same world, seed and number of scans: ESS with PK covers more over the mission than without
  // and than the frontier baseline: the area under its S_M curve (Fig. 4.13), the sum of S_M
  // terrestrial after each of the 8 scans, is the largest. (After 5 scans of this small cell the
  // two ESS variants are within 0.001 of each other, so the final S_M alone would not tell.)
  TempDir t;
  ASSERT_EQ(runTool("ess-world", "disturb " + src("datasets/worlds/cell") + " --preset medium --out " + (t / "truth"), t).status, 0);
  auto p = params(t, {{"terrestrial_res_deg", "0.5"}, {"total_scans", "8"}, {"pk_sps", "5"}, {"save_scans", "false"}}, "p.ini");
  double area[3] = {0, 0, 0};
  const char* strategies[] = {"ess_pk", "ess_nopk", "frontier"};
  for (int k = 0; k < 3; ++k) {
    const std::string out = t / strategies[k];
    const auto r = runTool("ess-offline", src("datasets/worlds/cell") + " " + (t / "truth") + " --params " + p + " --strategy " +
                                              strategies[k] + " --out " + out, t);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto m = csv(out + "/metrics.csv");
    ASSERT_EQ(m.size(), 9u) << strategies[k];
    for (std::size_t i = 1; i < m.size(); ++i) area[k] += std::stod(m[i][2]);
  }
  EXPECT_GT(area[0], area[1]) << "PK " << area[0] << " vs no PK " << area[1];
  EXPECT_GT(area[0], area[2]) << "ESS with PK " << area[0] << " vs frontier " << area[2];
}

TEST(EssOffline, ReturnsFromWallsOnVoxelBoundariesAreNotFalseOccupied) {
  // The cell's walls and roof lie on voxel boundaries. Without mixed pixels (as in the thesis's
  // simulator), nearly every terrestrial return lands in a truth-occupied voxel or in one the
  // truth leaves out: M_f stays below 1 % of the occupied voxels measured. Before the scoring
  // truth left out the voxels below such faces, it was about a third.
  TempDir t;
  const std::string w = src("datasets/worlds/cell");
  const auto p = params(t, {{"terrestrial_res_deg", "1.0"}, {"total_scans", "3"}, {"pk_sps", "3"}, {"save_scans", "false"},
                            {"scanner.terrestrial/mixed_pixel_probability", "0"}}, "p.ini");
  const auto r = runTool("ess-offline", w + " " + w + " --params " + p + " --out " + (t / "run"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto m = csv(t / "run/metrics.csv");
  ASSERT_EQ(m.size(), 4u);
  for (std::size_t k = 1; k < m.size(); ++k) {
    const double H_o = std::stod(m[k][7]), M_f = std::stod(m[k][8]);
    EXPECT_GT(H_o, 10000) << k;
    EXPECT_LT(M_f, 0.01 * (H_o + M_f)) << "scan " << k << ": H_o " << H_o << ", M_f " << M_f;
  }
}

TEST(EssOffline, ModelDivisionTakesThePartsOneAfterAnother) {
  // Sec. 3.4.7, variant 2: the cell world in 2 x 2 parts; each part's NBS scans form one block.
  TempDir t;
  const std::string w = src("datasets/worlds/cell");
  const auto p = params(t, {{"terrestrial_res_deg", "1.0"}, {"total_scans", "10"}, {"save_scans", "false"},
                            {"nbs_division", "true"}, {"pk/parts_x", "2"}, {"pk/parts_y", "2"}, {"nbs/min_gain", "400"}}, "p.ini");
  const auto r = runTool("ess-offline", w + " " + w + " --params " + p + " --strategy ess_nopk --out " + (t / "run"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = ess::io::readSpsCsv(t / "run/sps.csv");
  ASSERT_GE(rows.size(), 3u);
  std::vector<int> parts;
  for (const auto& row : rows)
    if (row.phase == "nbs" && row.part != -1) parts.push_back(row.part);
  ASSERT_GE(parts.size(), 2u) << r.err;
  std::set<int> finished;
  for (std::size_t i = 1; i < parts.size(); ++i)
    if (parts[i] != parts[i - 1]) {
      finished.insert(parts[i - 1]);
      EXPECT_EQ(finished.count(parts[i]), 0u) << "part " << parts[i] << " resumed after it was done";
    }
  EXPECT_NE(r.err.find("done (best gain below 400)"), std::string::npos) << r.err;
}

TEST(EssOffline, TimeBudgetStopsTheMission) {
  TempDir t;
  const std::string w = src("datasets/worlds/cell");
  // 3 scans of 100 s plus the drive between them exceed 250 s: the third scan never starts.
  const auto p = params(t, {{"terrestrial_res_deg", "1.0"}, {"total_scans", "6"}, {"pk_sps", "2"}, {"save_scans", "false"},
                            {"time_budget_s", "250"}, {"scan_duration_s", "100"}}, "p.ini");
  const auto r = runTool("ess-offline", w + " " + w + " --params " + p + " --out " + (t / "run"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = ess::Json::parse(ess::io::readFile(t / "run/summary.json"));
  EXPECT_EQ(s.at("nbs.stop_reason").get<std::string>(), "time budget");
  EXPECT_EQ(s.at("nbs.num_scans").get<double>(), 3);
  EXPECT_GE(s.at("nbs.mission_time_s").get<double>(), 300);
}

TEST(EssOffline, BadInputIsAClearError) {
  TempDir t;
  const std::string w = src("datasets/worlds/cell");
  auto a = runTool("ess-offline", w + " " + w + " --strategy greedy --out " + (t / "a"), t);
  EXPECT_EQ(a.status, 2);
  EXPECT_NE(a.err.find("unknown strategy 'greedy'"), std::string::npos) << a.err;
  auto b = runTool("ess-offline", w + " " + (t / "missing_world") + " --params " + params(t, kQuick, "p.ini") + " --out " + (t / "b"), t);
  EXPECT_EQ(b.status, 1);
  EXPECT_NE(b.err.find("missing_world"), std::string::npos) << b.err;
  auto c = runTool("ess-offline", w + " " + w + " --params " + params(t, {{"scanner.terrestrial/max_range_m", "-5"}}, "neg.ini") + " --out " + (t / "c"), t);
  EXPECT_EQ(c.status, 1);
  EXPECT_NE(c.err.find("neg.ini"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("range"), std::string::npos) << c.err;
  auto d = runTool("ess-offline", w + " " + w + " --params " + params(t, {{"ang_comb", "7"}}, "comb.ini") + " --out " + (t / "d"), t);
  EXPECT_EQ(d.status, 1);
  // The Ang comb is the experiment matrices' word; a parameter file sets [scanner.*] itself.
  EXPECT_NE(d.err.find("comb.ini:3: unknown key 'ang_comb' in [offline]"), std::string::npos) << d.err;
}

// A sweep matrix on the cell world over params/ess.ini at a coarse terrestrial resolution
// `res_deg`: `sweep_keys` are the [sweep] lines after params and worlds, `variants` the
// [variant.*] sections.
std::string cellMatrix(const TempDir& t, const std::string& res_deg, const std::string& sweep_keys,
                       const std::string& variants) {
  const std::string base = params(t, {{"terrestrial_res_deg", res_deg}}, "base.ini");
  const std::string matrix = t / "m.ini";
  ess::test::writeText(matrix, "[sweep]\nparams = " + base + "\nworlds = " + src("datasets/worlds/cell") + "\n" +
                                   sweep_keys + "save_scans = false\nterrestrial_res_deg = " + res_deg + "\n" + variants);
  return matrix;
}

TEST(EssOfflineSweep, RunsResumesAndSummarizes) {
  TempDir t;
  const std::string matrix = cellMatrix(t, "1.0", "disturbances = small\nang_combs = 0\nseeds = 3\nvariants = nopk pk\ntotal_scans = 3\n",
                                        "[variant.nopk]\nstrategy = ess_nopk\n[variant.pk]\nstrategy = ess_pk\npk_sps = 2\n");
  const std::string out = t / "sweep";
  const auto a = runTool("ess-offline", "sweep " + matrix + " --out " + out, t);
  ASSERT_EQ(a.status, 0) << a.err;
  EXPECT_NE(a.out.find("2 runs (2 now, 0 done before)"), std::string::npos) << a.out;
  for (const char* f : {"results.csv", "summary.md", "fig_4_13_coverage.png", "fig_4_11_height.png", "fig_4_11_disturbance.png",
                        "fig_4_12_strategies.png"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const auto rows = csv(out + "/results.csv");
  EXPECT_EQ(rows.size(), 1u + 2 * 3);  // header + 2 runs x 3 scans
  // Simulated mission time at the end of each scan: path / speed + scans x scan duration
  // (params/ess.ini: 0.5 m/s, 180 s), so growing by at least 180 s per scan within a run.
  ASSERT_EQ(rows[0].back(), "mission_time_s");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double t_s = std::stod(rows[i].back()), path = rows[i][9].empty() ? 0.0 : std::stod(rows[i][9]);
    const int scan = std::stoi(rows[i][7]);
    EXPECT_NEAR(t_s, path / 0.5 + 180.0 * scan, 0.1) << i;
  }
  const std::string md = ess::io::readFile(out + "/summary.md");
  EXPECT_NE(md.find("| pk | 0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("against simulated mission time"), std::string::npos) << md;
  EXPECT_NE(md.find("h of mission time the highest mean S_M is"), std::string::npos) << md;
  // Resumption: nothing is run again; a run without its summary is.
  const auto b = runTool("ess-offline", "sweep " + matrix + " --out " + out, t);
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_NE(b.out.find("2 runs (0 now, 2 done before)"), std::string::npos) << b.out;
  fs::remove(out + "/cell_small_comb0_h1.0_s3_pk/summary.json");
  const auto c = runTool("ess-offline", "sweep " + matrix + " --out " + out, t);
  EXPECT_NE(c.out.find("2 runs (1 now, 1 done before)"), std::string::npos) << c.out;
}

// Issue #18 item 5: summary.md compares the settings' influence with Fig. 4.11 (the final S_M per
// sensor height and per model disturbance, their spread) and the 3D prior with the 2D one
// (Fig. 4.12), from the runs' own summary.json.
TEST(EssOfflineSweep, TheSummaryComparesTheHeightAndTheDisturbanceWithFig411) {
  TempDir t;
  const std::string matrix =
      cellMatrix(t, "2.0", "disturbances = small big\nang_combs = 0\nsensor_heights_m = 0.8 1.0\nseeds = 1\nvariants = p_2d p_3d\ntotal_scans = 2\n",
                 "[variant.p_2d]\nstrategy = ess_pk\npk_sps = 2\nvisibility = 2d\n"
                 "[variant.p_3d]\nstrategy = ess_pk\npk_sps = 2\nvisibility = 3d_forward\n");
  const std::string out = t / "sweep";
  const auto a = runTool("ess-offline", "sweep " + matrix + " --out " + out + " --jobs 2", t);
  ASSERT_EQ(a.status, 0) << a.err;
  EXPECT_NE(a.out.find("sweep: cell: 8 missions"), std::string::npos) << a.out;
  // The expected table, from each run's summary.json.
  std::map<std::string, double> sm;  // run id -> final S_M terrestrial
  for (const auto& e : fs::directory_iterator(out))
    if (fs::is_regular_file(e.path() / "summary.json"))
      sm[e.path().filename().string()] =
          ess::Json::parse(ess::io::readFile((e.path() / "summary.json").string())).at("coverage.S_M_terrestrial").get<double>();
  ASSERT_EQ(sm.size(), 8u);
  auto mean = [&](const std::string& variant, const std::string& part) {
    double s = 0;
    int n = 0;
    for (const auto& [id, v] : sm)
      if (id.size() > variant.size() && id.compare(id.size() - variant.size(), variant.size(), variant) == 0 &&
          id.find(part) != std::string::npos)
        s += v, ++n;
    EXPECT_EQ(n, 2) << variant << " " << part;
    return s / n;
  };
  auto f3 = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", v);
    return std::string(b);
  };
  const std::string md = ess::io::readFile(out + "/summary.md");
  EXPECT_NE(md.find("## The sensor height and the model disturbance (Fig. 4.11)"), std::string::npos) << md;
  double worst_h = 0, worst_d = 0;
  for (const std::string v : {"p_2d", "p_3d"}) {
    const double h08 = mean(v, "_h0.8_"), h10 = mean(v, "_h1.0_"), sm_small = mean(v, "_small_"), sm_big = mean(v, "_big_");
    const std::string row_h = "| " + v + " | " + f3(h08) + " | " + f3(h10) + " | " + f3(std::abs(h08 - h10)) + " |";
    const std::string row_d = "| " + v + " | " + f3(sm_small) + " | " + f3(sm_big) + " | " + f3(std::abs(sm_small - sm_big)) + " |";
    EXPECT_NE(md.find(row_h), std::string::npos) << row_h << "\n" << md;
    EXPECT_NE(md.find(row_d), std::string::npos) << row_d << "\n" << md;
    worst_h = std::max(worst_h, std::abs(h08 - h10));
    worst_d = std::max(worst_d, std::abs(sm_small - sm_big));
  }
  EXPECT_NE(md.find("- The sensor height: the largest spread is " + f3(worst_h)), std::string::npos) << md;
  EXPECT_NE(md.find(worst_h <= 0.05 ? "almost the same, as in Fig. 4.11" : "not almost the same, unlike Fig. 4.11"),
            std::string::npos) << md;
  EXPECT_NE(md.find("- The model disturbance: the largest spread is " + f3(worst_d)), std::string::npos) << md;
  int higher = 0;
  for (const auto& [id, v] : sm)
    if (id.find("_p_3d") != std::string::npos) {
      std::string twin = id;
      twin.replace(twin.find("_p_3d"), 5, "_p_2d");
      ASSERT_TRUE(sm.count(twin)) << twin;
      higher += v > sm.at(twin);
    }
  EXPECT_NE(md.find("ends higher than its `_2d` twin in " + std::to_string(higher) + " of 4 runs"), std::string::npos) << md;
  // The runs table gives S_M's terms after the last scan, from the run's metrics.csv.
  const std::string id = "cell_big_comb0_h0.8_s1_p_3d";
  const auto m = csv(out + "/" + id + "/metrics.csv");
  ASSERT_EQ(m.size(), 3u);
  const double G_o = std::stod(m[2][9]);
  const std::string row = "| " + id + " | 2 | " + f3(sm.at(id)) + " | " + f3(std::stod(m[2][7]) / G_o) + " | " +
                          f3(std::stod(m[2][8]) / G_o) + " | ";
  EXPECT_NE(md.find(row), std::string::npos) << row << "\n" << md;
}

// Issue #18 item 4: the same small matrix serially, with --jobs 2 and through GNU parallel (local,
// interrupted after its first task, then resumed from its joblog) gives the same results.csv,
// plots and summary.md.
TEST(EssOfflineSweep, SerialJobsAndGnuParallelGiveTheSameResults) {
  TempDir t;
  const std::string matrix =
      cellMatrix(t, "2.0", "disturbances = small\nang_combs = 0\nseeds = 1 2\nvariants = nopk frontier\ntotal_scans = 2\n",
                 "[variant.nopk]\nstrategy = ess_nopk\n[variant.frontier]\nstrategy = frontier\n");
  const std::string serial = t / "serial", jobs = t / "jobs", par = t / "par";
  const auto a = runTool("ess-offline", "sweep " + matrix + " --out " + serial, t);
  ASSERT_EQ(a.status, 0) << a.err;
  const auto b = runTool("ess-offline", "sweep " + matrix + " --out " + jobs + " --jobs 2", t);
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_NE(b.out.find("4 runs (4 now, 0 done before)"), std::string::npos) << b.out;

  // GNU parallel over the task list, "interrupted" after its first task, then resumed.
  const std::string tasks = t / "tasks.txt", joblog = t / "joblog";
  const auto w = runTool("ess-offline", "sweep " + matrix + " --out " + par + " --write-tasks " + tasks + " --slurm " + (t / "sweep.sbatch"), t);
  ASSERT_EQ(w.status, 0) << w.err;
  EXPECT_NE(w.out.find("4 tasks"), std::string::npos) << w.out;
  const std::string lines = ess::test::slurp(tasks);
  EXPECT_EQ(std::count(lines.begin(), lines.end(), '\n'), 4);
  EXPECT_NE(ess::test::slurp(t / "sweep.sbatch").find("#SBATCH --array=1-4"), std::string::npos);
  ASSERT_EQ(std::system(("head -n 1 " + tasks + " | parallel --joblog " + joblog + " >/dev/null 2>&1").c_str()), 0);
  const auto early = runTool("ess-offline", "sweep " + matrix + " --out " + par + " --merge", t);
  EXPECT_EQ(early.status, 1);
  EXPECT_NE(early.err.find("3 of 4 runs are not finished"), std::string::npos) << early.err;
  const std::string first = par + "/cell_small_comb0_h1.0_s1_nopk/summary.json";
  ASSERT_TRUE(fs::exists(first));
  const auto first_time = fs::last_write_time(first);
  ASSERT_EQ(std::system(("parallel --joblog " + joblog + " --resume -j 2 < " + tasks + " >/dev/null 2>&1").c_str()), 0);
  EXPECT_EQ(fs::last_write_time(first), first_time) << "the resumed parallel run did not run the first task again";
  const auto jl = csv(joblog);
  EXPECT_EQ(jl.size(), 1u + 4u) << "joblog: a header and one line per task";
  const auto m = runTool("ess-offline", "sweep " + matrix + " --out " + par + " --merge", t);
  ASSERT_EQ(m.status, 0) << m.err;

  const std::string ref = ess::test::slurp(serial + "/results.csv");
  EXPECT_EQ(csv(serial + "/results.csv").size(), 1u + 4 * 2);
  for (const std::string& dir : {jobs, par}) {
    EXPECT_EQ(ess::test::slurp(dir + "/results.csv"), ref) << dir;
    for (const char* f : {"summary.md", "fig_4_13_coverage.png", "fig_4_11_height.png", "fig_4_12_strategies.png"})
      EXPECT_EQ(ess::test::slurp(dir + "/" + f), ess::test::slurp(serial + "/" + f)) << dir << "/" << f;
  }
}

TEST(EssOfflineSweep, BadMatricesAreClearErrors) {
  TempDir t;
  const std::string m1 = t / "missing.ini";
  ess::test::writeText(m1, "[sweep]\nworlds = /no/such/world\nvariants = a\n[variant.a]\nstrategy = ess_pk\n");
  const auto a = runTool("ess-offline", "sweep " + m1 + " --out " + (t / "o"), t);
  EXPECT_EQ(a.status, 1);
  EXPECT_NE(a.err.find("missing.ini:2: [sweep] worlds: '/no/such/world' is not a world directory"), std::string::npos) << a.err;
  const std::string m2 = t / "novariant.ini";
  ess::test::writeText(m2, "[sweep]\nworlds = " + src("datasets/worlds/cell") + "\nvariants = a b\n[variant.a]\nstrategy = ess_pk\n");
  const auto b = runTool("ess-offline", "sweep " + m2 + " --out " + (t / "o"), t);
  EXPECT_EQ(b.status, 1);
  EXPECT_NE(b.err.find("no section [variant.b]"), std::string::npos) << b.err;
  const std::string m3 = t / "badstrategy.ini";
  ess::test::writeText(m3, "[sweep]\nworlds = " + src("datasets/worlds/cell") + "\nvariants = a\ntotal_scans = 1\n[variant.a]\nstrategy = best\n");
  const auto c = runTool("ess-offline", "sweep " + m3 + " --out " + (t / "o"), t);
  EXPECT_EQ(c.status, 1);
  EXPECT_NE(c.err.find("strategy = 'best' is not one of ess_pk, ess_nopk, frontier"), std::string::npos) << c.err;
}

// Issue #11 item 10: an interrupted mission (SIGINT after a few scans) says so in its run
// directory; a rerun refuses with a clear message instead of starting again from scan 1 among the
// old scans; --force restarts it cleanly (no old scan left).
TEST(EssOffline, AnInterruptedMissionSaysSoAndForceRestartsCleanly) {
  TempDir t;
  const std::string w = src("datasets/worlds/cell"), out = t / "run";
  const std::string p = params(t, {{"terrestrial_res_deg", "0.5"}, {"total_scans", "12"}, {"pk_sps", "4"}}, "p.ini");
  const pid_t pid = ess::test::startTool("ess-offline", {w, w, "--params", p, "--out", out}, t / "run.log");
  for (int i = 0; i < 3000 && !fs::exists(out + "/scans/scan_03.pcd"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(out + "/scans/scan_03.pcd")) << ess::test::slurp(t / "run.log");
  kill(pid, SIGINT);
  EXPECT_EQ(ess::test::waitTool(pid), 128 + SIGINT);
  ASSERT_FALSE(fs::exists(out + "/summary.json"));
  const std::string status = ess::io::readFile(out + "/mission.status");
  EXPECT_EQ(status.find("state = done"), std::string::npos) << status;
  const auto again = runTool("ess-offline", w + " " + w + " --params " + p + " --out " + out, t);
  EXPECT_EQ(again.status, 1) << again.err;
  EXPECT_NE(again.err.find("interrupted"), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_TRUE(fs::exists(out + "/scans/scan_03.pcd"));  // nothing touched
  const std::string p2 = params(t, {{"terrestrial_res_deg", "1.0"}, {"total_scans", "2"}, {"pk_sps", "2"}}, "p2.ini");
  const auto forced = runTool("ess-offline", w + " " + w + " --params " + p2 + " --out " + out + " --force", t);
  ASSERT_EQ(forced.status, 0) << forced.err;
  std::set<std::string> scans;
  for (const auto& e : fs::directory_iterator(out + "/scans")) scans.insert(e.path().filename().string());
  EXPECT_EQ(scans, (std::set<std::string>{"scan_01.pcd", "scan_02.pcd", "scan_01.truth", "scan_02.truth"}));
  EXPECT_NE(ess::io::readFile(out + "/mission.status").find("state = done"), std::string::npos);
}

// Issue #11 item 10: --summary FILE on a full disk is an error naming FILE and the reason, and
// the run directory is not marked done (its summary.json is written last).
TEST(EssOffline, ASummaryOnAFullDiskIsAClearError) {
  TempDir t;
  const std::string w = src("datasets/worlds/cell"), out = t / "run";
  const std::string p = params(t, {{"terrestrial_res_deg", "1.0"}, {"total_scans", "2"}, {"pk_sps", "2"}, {"save_scans", "false"}}, "p.ini");
  const auto r = ess::test::runToolWithFullDir("ess-offline", w + " " + w + " --params " + p + " --out " + out + " --summary " +
                                                   (t / "full/s.json"), t, t / "full");
  if (r.status == 125) GTEST_SKIP() << "cannot mount a tmpfs in a private mount namespace: " << r.err;
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find(t / "full/s.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out + "/summary.json"));
  EXPECT_EQ(ess::io::readFile(out + "/mission.status").find("state = done"), std::string::npos);
}

// Issue #11 item 5: the run directory must not be, hold or lie inside a world.
TEST(EssOffline, AnOutputOverAWorldIsRefused) {
  TempDir t;
  const std::string w = t / "w";
  fs::copy(src("datasets/worlds/cell"), w, fs::copy_options::recursive);
  for (const std::string& out : {w, w + "/run", t.str()}) {
    const auto r = runTool("ess-offline", src("datasets/worlds/cell") + " " + w + " --params " + params(t, kQuick, "p.ini") +
                                              " --out " + out + " --force", t);
    EXPECT_EQ(r.status, 1) << out << ": " << r.err;
    EXPECT_NE(r.err.find("input"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(w + "/run"));
    EXPECT_FALSE(fs::exists(w + "/scans"));
  }
}

// Issue #11 item 10: an interrupted mission resumes (--resume): the scans it had saved are read
// back, not scanned again and not rewritten, and the mission ends exactly as an uninterrupted one.
TEST(EssOffline, AnInterruptedMissionResumesToTheSameResult) {
  TempDir t;
  const std::string w = src("datasets/worlds/cell"), full = t / "full", cut = t / "cut";
  const std::string p = params(t, {{"terrestrial_res_deg", "0.5"}, {"total_scans", "8"}, {"pk_sps", "4"}}, "p.ini");
  ASSERT_EQ(runTool("ess-offline", w + " " + w + " --params " + p + " --out " + full, t).status, 0);
  const pid_t pid = ess::test::startTool("ess-offline", {w, w, "--params", p, "--out", cut}, t / "cut.log");
  for (int i = 0; i < 3000 && !fs::exists(cut + "/scans/scan_03.pcd"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(cut + "/scans/scan_03.pcd")) << ess::test::slurp(t / "cut.log");
  kill(pid, SIGKILL);  // no chance to clean up: a power loss
  ess::test::waitTool(pid);
  ASSERT_FALSE(fs::exists(cut + "/summary.json"));
  const auto first = fs::last_write_time(cut + "/scans/scan_01.pcd");
  std::set<std::string> kept;
  for (const auto& e : fs::directory_iterator(cut + "/scans")) kept.insert(e.path().filename().string());
  const auto r = runTool("ess-offline", w + " " + w + " --params " + p + " --out " + cut + " --resume", t);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(ess::test::slurp(cut + "/offline.log").find("read back from"), std::string::npos);
  EXPECT_EQ(fs::last_write_time(cut + "/scans/scan_01.pcd"), first);  // read, not rewritten
  EXPECT_EQ(ess::io::readFile(cut + "/metrics.csv"), ess::io::readFile(full + "/metrics.csv")) << kept.size() << " scans kept";
  const auto a = ess::io::readSpsCsv(full + "/sps.csv"), b = ess::io::readSpsCsv(cut + "/sps.csv");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].xy, b[i].xy) << i;
    EXPECT_EQ(a[i].phase, b[i].phase) << i;
  }
  for (int i = 1; i <= 8; ++i) {
    char n[32];
    for (const char* ext : {"pcd", "truth"}) {
      std::snprintf(n, sizeof n, "/scans/scan_%02d.%s", i, ext);
      EXPECT_EQ(ess::io::readFile(cut + n), ess::io::readFile(full + n)) << n;
    }
  }
  EXPECT_NE(ess::io::readFile(cut + "/mission.status").find("state = done"), std::string::npos);
}
