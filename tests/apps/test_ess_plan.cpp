// End-to-end tests of ess-plan (the PK phase), as a user runs it.
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>

namespace fs = std::filesystem;
using ess::test::TempDir;

namespace {
using ess::test::runTool;
ess::test::ToolRun run(const std::string& tool, const std::string& args, const TempDir& t) {
  return runTool(tool, args, t);
}
std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// params/ess.ini with some [pk] keys overridden.
std::string paramsWith(const TempDir& t, const std::vector<std::pair<std::string, std::string>>& kv) {
  std::vector<std::tuple<std::string, std::string, std::string>> o;
  for (const auto& [k, v] : kv) o.emplace_back("pk", k, v);
  return ess::test::paramsOverriding(src("params/ess.ini"), t.str(), "ess.ini", o);
}
}  // namespace

TEST(EssPlan, HelpAndUsage) {
  TempDir t;
  const auto h = run("ess-plan", "--help", t);
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("usage: ess-plan"), std::string::npos);
  EXPECT_EQ(run("ess-plan", "", t).status, 2);
  EXPECT_EQ(run("ess-plan", "x --out y --bogus", t).status, 2);
}

TEST(EssPlan, PlansTheCellWorld) {
  TempDir t;
  const std::string out = t / "plan";
  const auto r = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"max_sps", "6"}}) + " --out " + out, t);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"sps.csv", "sps.json", "paths.csv", "candidates.csv", "visibility.ply", "pk_output.png",
                        "pk_candidates.png", "pk_visibility_3d.png", "summary.json", "plan.log"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const auto s = ess::Json::parse(ess::io::readFile(out + "/summary.json"));
  EXPECT_EQ(s.at("pk.status").get<std::string>(), "ok");
  EXPECT_EQ(s.at("pk.num_sps").get<double>(), 6);
  EXPECT_GT(s.at("pk.num_candidates").get<double>(), 20);
  EXPECT_GT(s.at("pk.predicted_coverage").get<double>(), 0.3);
  EXPECT_LE(s.at("pk.path_length_2opt_m").get<double>(), s.at("pk.path_length_greedy_m").get<double>() + 1e-9);
  for (const char* k : {"pk.runtime_s", "pk.path_length_greedy_m"}) EXPECT_NE(ess::jsonFind(s, k), nullptr) << k;
  // The first SP is the start of the cell world (-5.95, -4.45).
  std::ifstream csv(out + "/sps.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "index,phase,x_m,y_m,path_m,gain,decision_s,scan_file,part,selection_rank,cumulative_coverage,is_start,status,reason");
  const auto sps = ess::io::readSpsCsv(out + "/sps.csv");
  ASSERT_EQ(sps.size(), 6u);
  EXPECT_EQ(sps[0].index, 1);
  EXPECT_EQ(sps[0].phase, "pk");
  EXPECT_NEAR(sps[0].xy.x(), -5.95, 1e-9);
  EXPECT_NEAR(sps[0].xy.y(), -4.45, 1e-9);
  EXPECT_EQ(sps[0].selection_rank, 1);
  EXPECT_EQ(sps[0].is_start, true);
  EXPECT_FALSE(sps[0].path_m.has_value());
  EXPECT_GT(sps[0].gain.value_or(0), 0u);
  // A second plan into the same directory needs --force.
  EXPECT_EQ(run("ess-plan", src("datasets/worlds/cell") + " --params " + (t / "ess.ini") + " --out " + out, t).status, 1);
}

TEST(EssPlan, FailureIsAReasonCodeInTheSummary) {
  TempDir t;
  const std::string out = t / "plan";
  // The start on the car body holder at the cell's centre.
  const auto r = run("ess-plan", src("datasets/worlds/cell") + " --params " +
                                     paramsWith(t, {{"start_x_m", "0"}, {"start_y_m", "0"}}) + " --out " + out, t);
  EXPECT_EQ(r.status, 3) << r.err;
  const auto s = ess::Json::parse(ess::io::readFile(out + "/summary.json"));
  const std::string st = s.at("pk.status").get<std::string>();
  EXPECT_TRUE(st == "start_occupied" || st == "start_unreachable") << st;
  EXPECT_NE(r.err.find("planning failed"), std::string::npos);
}

TEST(EssPlan, BadParamsNameTheFileAndKey) {
  TempDir t;
  const auto a = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"candidate_step_m", "one"}}) +
                                     " --out " + (t / "p"), t);
  EXPECT_EQ(a.status, 1);
  EXPECT_NE(a.err.find("ess.ini:3: [pk] candidate_step_m = 'one' is not a number"), std::string::npos) << a.err;
  const auto b = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"visibility", "4d"}}) +
                                     " --out " + (t / "p"), t);
  EXPECT_EQ(b.status, 1);
  EXPECT_NE(b.err.find("visibility = '4d' is not one of 2d, 3d_forward, 3d_exact"), std::string::npos) << b.err;
  const auto c = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"candidate_step_m", "-1"}}) +
                                     " --out " + (t / "p"), t);
  EXPECT_EQ(c.status, 1);
  EXPECT_NE(c.err.find("ess.ini:3: [pk] candidate_step_m = '-1' is out of range (> 0)"), std::string::npos) << c.err;
  EXPECT_FALSE(fs::exists(t / "p"));
}

TEST(EssPlan, PlansFromAnOctomapFile) {
  TempDir t;
  ASSERT_EQ(run("ess-world", "generate " + src("datasets/worlds/cell") + " --no-ply --density 100 --out " + (t / "w"), t).status, 0);
  const std::string out = t / "plan";
  const auto r = run("ess-plan", (t / "w/world.bt") + " --params " +
                                     paramsWith(t, {{"start_x_m", "-5.95"}, {"start_y_m", "-4.45"}, {"max_sps", "3"}, {"visibility", "2d"}}) +
                                     " --out " + out, t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = ess::Json::parse(ess::io::readFile(out + "/summary.json"));
  EXPECT_EQ(s.at("pk.num_sps").get<double>(), 3);
  EXPECT_EQ(s.at("pk.visibility").get<std::string>(), "2d");
}

using ess::test::hasPartialDir;

// Issue #11 item 9: on a full disk (here: every file larger than 200 kB fails, as visibility.ply
// does) the plan leaves nothing behind, a rerun works, and a failed --force keeps the old plan.
TEST(EssPlan, AFullDiskLeavesNoPartialPlan) {
  TempDir t;
  const std::string out = t / "plan", args = src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"max_sps", "6"}});
  const auto full = ess::test::runToolWithFileSizeLimit("ess-plan", args + " --out " + out, t, 200000);
  EXPECT_EQ(full.status, 1) << full.err;
  EXPECT_NE(full.err.find("visibility.ply"), std::string::npos) << full.err;
  EXPECT_FALSE(fs::exists(out + "/sps.csv"));
  EXPECT_FALSE(fs::exists(out + "/sps.json"));
  EXPECT_FALSE(fs::exists(out + "/visibility.ply"));
  EXPECT_FALSE(hasPartialDir(t.str()));
  const auto again = run("ess-plan", args + " --out " + out, t);
  ASSERT_EQ(again.status, 0) << again.err;
  const std::string sps = ess::io::readFile(out + "/sps.csv");
  const auto size = fs::file_size(out + "/visibility.ply");
  // --force on a full disk: the previous plan stays whole.
  const auto forced = ess::test::runToolWithFileSizeLimit("ess-plan", args + " --out " + out + " --force", t, 200000);
  EXPECT_EQ(forced.status, 1) << forced.err;
  EXPECT_EQ(ess::io::readFile(out + "/sps.csv"), sps);
  EXPECT_EQ(fs::file_size(out + "/visibility.ply"), size);
  EXPECT_FALSE(hasPartialDir(t.str()));
  // --force replaces the plan: a 2D plan has no pk_visibility_3d.png, the old one goes.
  ASSERT_TRUE(fs::exists(out + "/pk_visibility_3d.png"));
  const auto two_d = run("ess-plan", src("datasets/worlds/cell") + " --params " +
                                         paramsWith(t, {{"max_sps", "4"}, {"visibility", "2d"}}) + " --out " + out + " --force", t);
  ASSERT_EQ(two_d.status, 0) << two_d.err;
  EXPECT_FALSE(fs::exists(out + "/pk_visibility_3d.png"));
  EXPECT_EQ(ess::io::readSpsCsv(out + "/sps.csv").size(), 4u);
}

// Issue #11 item 5: the plan is not written over, into or around its prior world.
TEST(EssPlan, AnOutputOverThePriorIsRefused) {
  TempDir t;
  const std::string w = t / "w";
  fs::copy(src("datasets/worlds/cell"), w, fs::copy_options::recursive);
  for (const std::string& out : {w, w + "/plan", t.str()}) {
    const auto r = run("ess-plan", w + " --out " + out + " --force", t);
    EXPECT_EQ(r.status, 1) << out << ": " << r.err;
    EXPECT_NE(r.err.find("input"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(w + "/sps.csv"));
    EXPECT_FALSE(fs::exists(w + "/plan"));
    EXPECT_TRUE(fs::is_directory(w + "/templates"));
  }
}

// Issue #11 items 6, 14 and 15: a resolution that puts the floor into the projection band, a
// model division beyond its bound and an absurd SP count are refused with the parameter's name,
// the file and the line (not "start inside an obstacle", minutes of work, or "must be >= 1").
TEST(EssPlan, ImpossibleParametersAreRefusedNamingThem) {
  TempDir t;
  const auto a = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"resolution_m", "0.2"}}) +
                                     " --out " + (t / "p"), t);
  EXPECT_EQ(a.status, 1);
  EXPECT_NE(a.err.find("resolution_m = 0.2 puts the floor voxels' centres inside the projection band"), std::string::npos) << a.err;
  const auto b = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"parts_x", "100000"}}) +
                                     " --out " + (t / "p"), t);
  EXPECT_EQ(b.status, 1);
  EXPECT_NE(b.err.find("ess.ini:3: [pk] parts_x = '100000' is out of range [1, 64]"), std::string::npos) << b.err;
  const auto c = run("ess-plan", src("datasets/worlds/cell") + " --params " + paramsWith(t, {{"max_sps", "1e18"}}) +
                                     " --out " + (t / "p"), t);
  EXPECT_EQ(c.status, 1);
  EXPECT_NE(c.err.find("ess.ini:3: [pk] max_sps = '1e18' is out of range [1, 100000]"), std::string::npos) << c.err;
  EXPECT_FALSE(fs::exists(t / "p"));
}
