// The configuration layer across the tools (issue #10): the committed params/*.ini are what the
// declarations print, every tool rejects an unknown key naming FILE:LINE and the nearest key,
// --print-params prints the effective values, and [robot] changed once reaches every reader.
#include "ess/check_job/check_params.hpp"
#include "ess/io/fs.hpp"
#include "ess/nodes/app.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/sweep.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using ess::test::runTool;
using ess::test::TempDir;

namespace {

std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// "[section]" -> its text up to the next section (comments and keys), without blank lines at the end.
std::map<std::string, std::string> sections(const std::string& text) {
  std::map<std::string, std::string> out;
  std::istringstream in(text);
  std::string line, name, body;
  auto flush = [&] {
    if (name.empty()) return;
    while (!body.empty() && body.back() == '\n' && body.size() >= 2 && body[body.size() - 2] == '\n') body.pop_back();
    out[name] = body;
  };
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '[') {
      flush();
      name = line;
      body.clear();
    }
    if (!name.empty()) body += line + "\n";
  }
  flush();
  return out;
}

struct Tool {
  std::string exe, args, params;          // params: the default file (relative to the repository)
  std::string run;                        // a command line that would run (OUT: the output)
  std::vector<std::string> files;         // the committed files whose sections it prints
  std::string section, key, typo, nearest;  // an unknown-key case
};

const std::vector<Tool> kTools = {
    {"ess-plan", "", "params/ess.ini", "x --out OUT", {"params/ess.ini", "params/robot.ini"}, "pk", "", "candidate_stepm", "candidate_step_m"},
    {"ess-offline", "", "params/ess.ini", "x y --out OUT", {"params/ess.ini", "params/robot.ini"}, "offline", "", "total_scan", "total_scans"},
    {"ess-check", "", "params/check.ini", "x --prior y --out OUT", {"params/check.ini"}, "check", "", "voxel_mm", "voxel_m"},
    {"ess-register", "", "params/register.ini", "x --prior y --out OUT", {"params/register.ini"}, "registration", "", "max_rang_m", "max_range_m"},
    {"ess-world", "generate", "params/world.ini", "generate x --out OUT", {"params/world.ini"}, "generate", "", "resolutoin_m", "resolution_m"},
    {"ess-husky", "", "params/deploy/nodes.ini", "x", {"params/deploy/nodes.ini", "params/robot.ini"}, "husky", "", "max_v_mp", "max_v_mps"},
    {"ess-leica", "", "params/deploy/nodes.ini", "x --out OUT", {"params/deploy/nodes.ini", "params/robot.ini"}, "leica", "", "duraton_s", "duration_s"},
    {"ess-renderer", "", "params/deploy/nodes.ini", "x --run-dir OUT", {"params/deploy/nodes.ini", "params/robot.ini"}, "renderer", "", "lidar_period", "lidar_period_ms"},
    {"ess-nav", "", "params/deploy/nodes.ini", "x", {"params/deploy/nodes.ini", "params/robot.ini"}, "nav", "", "max_step", "max_step_m"},
    {"ess-controller", "", "params/deploy/nodes.ini", "x --run-dir OUT", {"params/deploy/nodes.ini", "params/robot.ini"}, "controller", "", "max_sp", "max_sps"},
    {"ess-report", "", "params/ess.ini", "x --prior y --truth z", {"params/ess.ini", "params/robot.ini"}, "pk", "", "resolutoin_m", "resolution_m"},
    {"ess-teleop", "", "params/deploy/nodes.ini", "", {"params/deploy/nodes.ini", "params/robot.ini"}, "teleop", "", "deadzon", "deadzone"},
    {"ess-planner", "", "params/deploy/nodes.ini", "--world x --run-dir OUT", {"params/deploy/nodes.ini", "params/robot.ini", "params/ess.ini"}, "planner", "", "point_strid", "point_stride"},
    {"ess-naex", "", "params/deploy/nodes.ini", "x y --out OUT", {"params/deploy/nodes.ini", "params/robot.ini"}, "exploration", "", "max_path", "max_path_m"},
};

}  // namespace

TEST(ParamsFiles, CommittedFilesAreWhatTheDeclarationsPrint) {
  TempDir t;
  for (const auto& tool : kTools) {
    const auto r = runTool(tool.exe, tool.args + " --print-params --params " + src(tool.params), t);
    ASSERT_EQ(r.status, 0) << tool.exe << ": " << r.err;
    const auto printed = sections(r.out);
    std::size_t seen = 0;
    for (const auto& f : tool.files)
      for (const auto& [name, body] : sections(ess::io::readFile(src(f)))) {
        ++seen;
        ASSERT_TRUE(printed.count(name)) << tool.exe << " does not print " << name << " of " << f;
        EXPECT_EQ(printed.at(name), body) << tool.exe << ": " << f << " " << name
                                          << " differs from the declaration (run scripts/params-refresh)";
      }
    EXPECT_EQ(seen, printed.size()) << tool.exe << " prints sections no committed file holds";
  }
}

TEST(ParamsFiles, EveryToolRejectsAnUnknownKeyNamingFileLineAndTheNearestKey) {
  TempDir t;
  for (const auto& tool : kTools) {
    const std::string p = ess::test::paramsOverriding(src(tool.params), t.str(), tool.exe + ".ini",
                                                      {{tool.section, tool.typo, "1"}});
    std::string run = tool.run;
    if (run.find("OUT") != std::string::npos) run.replace(run.find("OUT"), 3, t / "o");
    const auto r = runTool(tool.exe, run + " --params " + p, t);
    EXPECT_NE(r.status, 0) << tool.exe;
    // The override file is "@include BASE" then "[section]" then the typo: line 3.
    const std::string want = p + ":3: unknown key '" + tool.typo + "' in [" + tool.section + "] (did you mean '" +
                             tool.nearest + "'?)";
    EXPECT_NE(r.err.find(want), std::string::npos) << tool.exe << ": " << r.err;
    EXPECT_FALSE(fs::exists(t / "o")) << tool.exe;
    // A misspelled section too.
    const std::string q = ess::test::paramsOverriding(src(tool.params), t.str(), tool.exe + "2.ini",
                                                      {{tool.section + "x", "a", "1"}});
    const auto r2 = runTool(tool.exe, tool.args + " --print-params --params " + q, t);
    EXPECT_NE(r2.status, 0) << tool.exe;
    EXPECT_NE(r2.err.find(q + ":3: unknown section [" + tool.section + "x] (did you mean [" + tool.section + "]?)"),
              std::string::npos)
        << tool.exe << ": " << r2.err;
  }
  // The launcher's deployment files as well.
  ess::test::writeText(t / "d.ini", "[deploy]\nprocesses = a\n[a]\ncommand = x\nrespwn = true\n");
  const auto l = runTool("ess-launch", (t / "d.ini") + " --dry-run", t);
  EXPECT_EQ(l.status, 1);
  EXPECT_NE(l.err.find(":5: unknown key 'respwn' in [a] (did you mean 'respawn'?)"), std::string::npos) << l.err;
}

TEST(ParamsFiles, PrintParamsShowsTheEffectiveValues) {
  TempDir t;
  const std::string p = ess::test::paramsOverriding(src("params/ess.ini"), t.str(), "e.ini",
                                                    {{"nbs", "min_gain", "77"}, {"robot", "lidar_height_m", "0.8"}});
  for (const char* exe : {"ess-plan", "ess-offline"}) {
    const auto r = runTool(exe, "--print-params --params " + p, t);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("# voxels, default 50, >= 0: below this best gain"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\nmin_gain = 77\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\nlidar_height_m = 0.8\n"), std::string::npos);
  }
  const auto w = runTool("ess-world", "generate --print-params --resolution 0.05", t);
  ASSERT_EQ(w.status, 0) << w.err;
  EXPECT_NE(w.out.find("\nresolution_m = 0.05\n"), std::string::npos) << w.out;
  const auto l = runTool("ess-launch", src("params/deploy/sim.ini") + " --print-params", t);
  ASSERT_EQ(l.status, 0) << l.err;
  EXPECT_NE(l.out.find("\nprocesses = husky leica renderer slam nav planner controller\n"), std::string::npos) << l.out;
  const auto b = runTool("ess-bench", "--print-params --source " + std::string(ESS_SOURCE_DIR), t);
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_NE(b.out.find("\n[check]\n"), std::string::npos);
}

// One value for every reader: the footprint radius and the mounts of params/robot.ini.
TEST(ParamsFiles, RobotSectionChangedOnceReachesEveryReader) {
  TempDir t;
  fs::create_directories(t / "params/deploy");
  for (const char* f : {"params/ess.ini", "params/check.ini", "params/deploy/nodes.ini"})
    fs::copy_file(src(f), t / f);
  std::string robot = ess::io::readFile(src("params/robot.ini"));
  auto set = [&robot](const std::string& key, const std::string& v) {
    const auto at = robot.find("\n" + key + " = ");
    ASSERT_NE(at, std::string::npos) << key;
    robot.replace(at + 1, robot.find('\n', at + 1) - at - 1, key + " = " + v);
  };
  set("footprint_radius_m", "0.55");
  set("terrestrial_height_m", "1.2");
  set("lidar_height_m", "0.7");
  ess::test::writeText(t / "params/robot.ini", robot);

  const auto ess_params = ess::pipeline::readEssParams(t / "params/ess.ini");
  const auto plan = ess_params.plan();
  EXPECT_DOUBLE_EQ(plan.pk.robot_radius_m, 0.55);                        // ess-plan
  EXPECT_DOUBLE_EQ(plan.pk.scanner.sensor_height_m, 1.2);
  const auto off = ess_params.offline();
  EXPECT_DOUBLE_EQ(off.mission.pk.robot_radius_m, 0.55);                 // ess-offline: PK and NBS
  EXPECT_DOUBLE_EQ(off.mission.nbs.robot_radius_m, 0.55);
  const auto scanners = ess::pipeline::offlineScanners(off);
  EXPECT_DOUBLE_EQ(scanners.terrestrial.model.sensor_height_m, 1.2);
  EXPECT_DOUBLE_EQ(scanners.lidar.model.sensor_height_m, 0.7);
  const auto nodes = ess::nodes::readNodesParams(t / "params/deploy/nodes.ini");
  EXPECT_DOUBLE_EQ(nodes.husky.base.robot_radius_m, 0.55);               // ess-husky collides with it
  EXPECT_DOUBLE_EQ(nodes.leica.sensor_height_m, 1.2);                    // ess-leica
  EXPECT_DOUBLE_EQ(nodes.renderer.lidar_height_m, 0.7);                  // ess-renderer
  EXPECT_DOUBLE_EQ(ess::sim::lidarSpec(nodes.sensors).model.sensor_height_m, 0.7);
  EXPECT_DOUBLE_EQ(ess::sim::terrestrialSpec(nodes.sensors).model.sensor_height_m, 1.2);
  // And the tools print the one value.
  for (const char* exe : {"ess-plan", "ess-husky", "ess-leica", "ess-renderer"}) {
    const std::string file = std::string(exe) == "ess-plan" ? "params/ess.ini" : "params/deploy/nodes.ini";
    const auto r = runTool(exe, "--print-params --params " + (t / file), t);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("\nfootprint_radius_m = 0.55\n"), std::string::npos) << exe;
  }
}

// The demo's and the field's mission (params/deploy/mission_ess.ini, issue #18) is params/ess.ini
// with the exact PK visibility, and nothing else changed.
TEST(ParamsFiles, TheDeployedMissionIsEssIniWithTheExactPkVisibility) {
  TempDir t;
  const auto a = runTool("ess-offline", "--print-params --params " + src("params/ess.ini"), t);
  const auto b = runTool("ess-offline", "--print-params --params " + src("params/deploy/mission_ess.ini"), t);
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  std::istringstream sa(a.out), sb(b.out);
  std::string la, lb, section;
  std::vector<std::string> diffs;
  while (std::getline(sa, la) && std::getline(sb, lb)) {
    if (!la.empty() && la[0] == '[') section = la;
    if (la != lb) diffs.push_back(section + " " + la + " -> " + lb);
  }
  EXPECT_FALSE(std::getline(sa, la) || std::getline(sb, lb)) << "different lengths";
  ASSERT_EQ(diffs.size(), 1u) << (diffs.empty() ? std::string() : diffs[0]);
  EXPECT_EQ(diffs[0], "[pk] visibility = 3d_forward -> visibility = 3d_exact");
  for (const char* deploy : {"params/deploy/sim.ini", "params/deploy/field.ini"}) {
    const auto l = runTool("ess-launch", src(deploy) + " --dry-run --run-dir " + (t / "run"), t);
    ASSERT_EQ(l.status, 0) << l.err;
    EXPECT_NE(l.out.find("--mission-params " + src("params/deploy/mission_ess.ini")), std::string::npos) << deploy << "\n" << l.out;
  }
}

// Every experiment matrix (a file with a [sweep] section) under params/experiments/ expands (its worlds, variants and keys are
// valid), and the Sec. 4.2.2 slices are parts of the whole matrix: each of their runs is a run of
// sec_4_2_2.ini with the same id.
TEST(ParamsFiles, EveryExperimentMatrixExpandsAndTheSlicesArePartsOfTheirMatrix) {
  std::map<std::string, std::vector<ess::pipeline::SweepRun>> runs;
  for (const auto& e : fs::directory_iterator(std::string(ESS_SOURCE_DIR) + "/params/experiments")) {
    // The experiment matrices; the other files there are a tool's parameters (naex_nine.ini).
    if (e.path().extension() != ".ini" || ess::io::readFile(e.path().string()).find("[sweep]") == std::string::npos)
      continue;
    ASSERT_NO_THROW(runs[e.path().stem().string()] = ess::pipeline::expandSweep(e.path().string())) << e.path();
    EXPECT_FALSE(runs[e.path().stem().string()].empty()) << e.path();
  }
  ASSERT_TRUE(runs.count("sec_4_2_2"));
  EXPECT_EQ(runs["sec_4_2_2"].size(), 1080u);
  std::set<std::string> whole;
  for (const auto& r : runs["sec_4_2_2"]) whole.insert(r.id);
  const std::map<std::string, std::size_t> slices = {{"sec_4_2_2_slice", 6}, {"sec_4_2_2_cell", 60}, {"sec_4_2_2_factory", 10}, {"sec_4_2_2_factory_disturbance", 30}};
  for (const auto& [name, n] : slices) {
    ASSERT_TRUE(runs.count(name)) << name;
    EXPECT_EQ(runs[name].size(), n) << name;
    for (const auto& r : runs[name]) EXPECT_TRUE(whole.count(r.id)) << name << ": " << r.id;
  }
}
