// End-to-end tests of ess-offline (one mission without the robot, Sec. 4.2) on the cell world.
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

namespace fs = std::filesystem;
using ess::test::runTool;
using ess::test::TempDir;

namespace {
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// params/ess.ini with [offline] keys replaced (quick runs: a coarse terrestrial scanner).
std::string params(const TempDir& t, const std::vector<std::pair<std::string, std::string>>& kv, const std::string& name) {
  std::string text = ess::io::readFile(src("params/ess.ini"));
  for (const auto& [k, v] : kv) {
    const std::regex line("(^|\\n)" + k + " = [^\\n]*");
    EXPECT_TRUE(std::regex_search(text, line)) << k;
    text = std::regex_replace(text, line, "$1" + k + " = " + v);
  }
  const std::string p = t / name;
  ess::test::writeText(p, text);
  return p;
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
                        "coverage.png", "summary.json", "offline.log", "scans/scan_01.ply", "scans/scan_08.ply"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const auto s = ess::Json::parse(ess::io::readFile(out + "/summary.json"));
  EXPECT_EQ(s.find("nbs.num_scans")->number(), 8);
  EXPECT_GT(s.find("nbs.path_length_m")->number(), 10);
  EXPECT_GT(s.find("coverage.S_M_terrestrial")->number(), 0.2);
  EXPECT_LE(s.find("coverage.S_M_terrestrial")->number(), 1.0);
  EXPECT_GT(s.find("coverage.S_M_lidar")->number(), 0.1);
  EXPECT_NE(s.find("nbs.mean_decision_s"), nullptr);
  // 4 PK SPs, then NBS; the coverage never drops from scan to scan for the terrestrial model.
  const auto sps = csv(out + "/sps.csv");
  ASSERT_EQ(sps.size(), 9u);
  for (int k = 1; k <= 4; ++k) EXPECT_EQ(sps[k][1], "pk");
  EXPECT_EQ(sps[5][1], "nbs");
  const auto m = csv(out + "/metrics.csv");
  ASSERT_EQ(m.size(), 9u);
  for (std::size_t k = 2; k < m.size(); ++k) EXPECT_GE(std::stod(m[k][2]) + 1e-9, std::stod(m[k - 1][2])) << k;
  // A saved scan has its pose and points near the sensor height's surroundings.
  const auto scan = ess::io::readScan(out + "/scans/scan_01.ply");
  EXPECT_GT(scan.points_world.size(), 10000u);
  EXPECT_NEAR(scan.sensor_pose_world.translation().z(), 1.0, 1e-9);
  EXPECT_NEAR(scan.sensor_pose_world.translation().x(), -5.95, 1e-6);
}

TEST(EssOffline, PriorKnowledgeExpeditesCoverage) {
  // Same world, seed and number of scans: ESS with PK covers more after N scans than without.
  TempDir t;
  ASSERT_EQ(runTool("ess-world", "disturb " + src("datasets/worlds/cell") + " --preset medium --out " + (t / "truth"), t).status, 0);
  auto p = params(t, {{"terrestrial_res_deg", "0.5"}, {"total_scans", "5"}, {"pk_sps", "5"}, {"save_scans", "false"}}, "p.ini");
  double sm[3] = {0, 0, 0};
  const char* strategies[] = {"ess_pk", "ess_nopk", "frontier"};
  for (int k = 0; k < 3; ++k) {
    const std::string out = t / strategies[k];
    const auto r = runTool("ess-offline", src("datasets/worlds/cell") + " " + (t / "truth") + " --params " + p + " --strategy " +
                                              strategies[k] + " --out " + out, t);
    ASSERT_EQ(r.status, 0) << r.err;
    sm[k] = ess::Json::parse(ess::io::readFile(out + "/summary.json")).find("coverage.S_M_terrestrial")->number();
  }
  EXPECT_GT(sm[0], sm[1]) << "PK " << sm[0] << " vs no PK " << sm[1];
  EXPECT_GT(sm[0], sm[2]) << "ESS with PK " << sm[0] << " vs frontier " << sm[2];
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
  auto c = runTool("ess-offline", w + " " + w + " --params " + params(t, {{"max_range_m", "-5"}}, "neg.ini") + " --out " + (t / "c"), t);
  EXPECT_EQ(c.status, 1);
  EXPECT_NE(c.err.find("neg.ini"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("range"), std::string::npos) << c.err;
  auto d = runTool("ess-offline", w + " " + w + " --params " + params(t, {{"ang_comb", "7"}}, "comb.ini") + " --out " + (t / "d"), t);
  EXPECT_EQ(d.status, 1);
  EXPECT_NE(d.err.find("ang_comb must be 0, 1 or 2"), std::string::npos) << d.err;
}
