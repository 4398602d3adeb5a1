// End-to-end tests of the ess-world executable, as a user runs it.
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <thread>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using ess::test::TempDir;

namespace {
using Run = ess::test::ToolRun;
Run run(const std::string& args, const TempDir& scratch) { return ess::test::runTool("ess-world", args, scratch); }

std::string dataset(const std::string& name) { return std::string(ESS_SOURCE_DIR) + "/datasets/worlds/" + name; }

// A copy of the cell world whose layout has `line` (1-based, header = 1) replaced.
void corruptCopy(const std::string& dst, int line, const std::string& replacement) {
  fs::copy(dataset("cell"), dst, fs::copy_options::recursive);
  std::ifstream in(dst + "/layout.tsv");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  ASSERT_LE(line, static_cast<int>(lines.size()));
  lines[line - 1] = replacement;
  std::ofstream o(dst + "/layout.tsv");
  for (const auto& l : lines) o << l << "\n";
}

std::size_t entriesIn(const std::string& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}
}  // namespace

TEST(EssWorld, HelpOnEveryCommand) {
  TempDir t;
  for (const char* c : {"--help", "generate --help", "disturb --help", "check --help", "builtin --help",
                        "templates --help"}) {
    const auto r = run(c, t);
    EXPECT_EQ(r.status, 0) << c;
    EXPECT_NE(r.out.find("usage: ess-world"), std::string::npos) << c;
  }
  const auto bad = run("frobnicate", t);
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("unknown command"), std::string::npos);
  EXPECT_EQ(run("generate x --out y --resolution -1", t).status, 2);
}

// Issue #11 item 6: at 0.2 m the floor voxels' centres (z 0.1) lie in the default projection band
// [0.1, 0.9]; the 2D map would be all obstacle. The combination is refused with the reason.
TEST(EssWorld, ResolutionThatPutsTheFloorInTheProjectionBandIsRefused) {
  TempDir t;
  const auto r = run("generate " + dataset("cell") + " --out " + (t / "o") + " --resolution 0.2", t);
  EXPECT_EQ(r.status, 2) << r.out << r.err;  // the command line's --resolution is the bad value
  EXPECT_NE(r.err.find("floor voxels' centres (z 0.1)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o"));
}

TEST(EssWorld, CellWorldGeneratesEndToEnd) {
  TempDir t;
  const std::string out = t / "cell_out";
  const auto r = run("generate " + dataset("cell") + " --out " + out + " --resolution 0.1", t);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"mesh.ply", "reference_cloud.pcd", "reference_cloud.ply", "occupancy.grid", "world.bt",
                        "projection.pgm", "projection.yaml", "projection.png", "manifest.json", "layout.tsv",
                        "world.ini"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  const auto m = ess::Json::parse(ess::io::readFile(out + "/manifest.json"));
  const auto& c = *m.find("counts");
  EXPECT_GE(c.at("objects").get<double>(), 15);
  EXPECT_GT(c.at("reference_points").get<double>(), 1e5);
  EXPECT_EQ(c.at("octomap_voxels").get<double>(), c.at("occupied_voxels").get<double>());
  EXPECT_EQ(c.at("footprint_overlaps").get<double>(), 0);
  // The reference density is 1 point / cm^2 of sampled surface (within 1 %).
  EXPECT_NEAR(c.at("reference_points").get<double>() / c.at("reference_area_m2").get<double>(), 10000, 100);
  // OctoMap's own tool reads the .bt.
  const std::string conv = "convert_octree " + out + "/world.bt " + (t / "w.ot") + " >/dev/null 2>&1";
  EXPECT_EQ(std::system(conv.c_str()), 0);
  EXPECT_GT(fs::file_size(t / "w.ot"), 100u);
  // Nothing else was left beside the output.
  EXPECT_EQ(entriesIn(t.str()), 4u);  // cell_out, stdout, stderr, w.ot
  // A second run refuses to overwrite, and --force replaces.
  EXPECT_EQ(run("generate " + dataset("cell") + " --out " + out, t).status, 1);
  EXPECT_EQ(run("generate " + dataset("cell") + " --out " + out + " --force --no-ply", t).status, 0);
  EXPECT_FALSE(fs::exists(out + "/reference_cloud.ply"));
}

struct BadCase {
  const char* what;
  int line;
  const char* row;
  const char* needle;
};

TEST(EssWorld, BadInputNamesFileAndLineAndLeavesNothing) {
  const BadCase cases[] = {
      {"unknown template", 3, "bad_obj\t0\t0\t0\t0\t0\t0\tno_such_template", "unknown template 'no_such_template'"},
      {"column count", 4, "bad_obj\t0\t0\t0\t0\t0\tcloset_small", "expected 8 columns"},
      {"non-number", 2, "bad_obj\t1.0\tbig\t0\t0\t0\t0\tcloset_small", "is not a number"},
      {"NaN", 5, "bad_obj\t1.0\t2.0\t0\t0\t0\tnan\tcloset_small", "is not finite"},
      {"duplicate", 3, "", "duplicate object name"},
      {"outside", 2, "bad_obj\t40.0\t2.0\t0\t0\t0\t0\tcloset_small", "outside the hall"},
  };
  for (const auto& bc : cases) {
    TempDir t;
    const std::string world = t / "world";
    std::string row = bc.row;
    if (std::string(bc.what) == "duplicate") {
      std::ifstream in(dataset("cell") + "/layout.tsv");
      std::string l;
      std::getline(in, l);
      std::getline(in, l);  // first object row: repeat it on line 3
      row = l;
    }
    corruptCopy(world, bc.line, row);
    for (const std::string cmd : {"generate", "disturb"}) {
      const std::string out = t / ("out_" + cmd);
      const std::string extra = cmd == "disturb" ? " --preset small" : "";
      const auto r = run(cmd + " " + world + " --out " + out + extra, t);
      EXPECT_EQ(r.status, 1) << bc.what << ": " << r.err;
      const std::string where = world + "/layout.tsv:" + std::to_string(bc.line) + ":";
      EXPECT_NE(r.err.find(where), std::string::npos) << bc.what << ": " << r.err;
      EXPECT_NE(r.err.find(bc.needle), std::string::npos) << bc.what << ": " << r.err;
      EXPECT_FALSE(fs::exists(out)) << bc.what;
    }
    EXPECT_EQ(entriesIn(t.str()), 3u) << bc.what;  // world, stdout, stderr: no partial output
  }
}

TEST(EssWorld, DisturbNineOnTheFactory) {
  TempDir t;
  const std::string out = t / "nine";
  const auto r = run("disturb " + dataset("factory") + " --preset nine --seed 1 --out " + out, t);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream csv(out + "/ground_truth.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header, "name,dx_m,dy_m,dz_m,dyaw_rad,shifted");
  int yes = 0, rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    if (line.size() > 4 && line.substr(line.size() - 4) == ",yes") ++yes;
  }
  EXPECT_EQ(yes, 9);
  EXPECT_GE(rows, 250);
  // The disturbed world is itself a valid world without overlaps.
  const auto check = run("check " + out, t);
  EXPECT_EQ(check.status, 0) << check.out << check.err;
  // Same seed, same ground truth.
  const auto r2 = run("disturb " + dataset("factory") + " --preset nine --seed 1 --out " + (t / "nine2"), t);
  ASSERT_EQ(r2.status, 0);
  EXPECT_EQ(ess::io::readFile(out + "/ground_truth.csv"), ess::io::readFile(t / "nine2/ground_truth.csv"));
}

// Issue #17: the 'real' preset re-poses, removes and adds, and records each.
TEST(EssWorld, DisturbRealRecordsReposedRemovedAndAddedObjects) {
  TempDir t;
  const std::string out = t / "real";
  const auto r = run("disturb " + dataset("factory") + " --preset real --seed 1 --out " + out, t);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream csv(out + "/ground_truth.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header, "name,dx_m,dy_m,dz_m,dyaw_rad,shifted,removed,reposed");
  int removed = 0, reposed = 0, rows = 0;
  std::vector<std::string> removed_names;
  while (std::getline(csv, line)) {
    ++rows;
    if (line.size() > 7 && line.substr(line.size() - 7) == ",yes,no") {
      ++removed;
      removed_names.push_back(line.substr(0, line.find(',')));
    }
    if (line.size() > 4 && line.substr(line.size() - 4) == ",yes" ) ++reposed;
  }
  EXPECT_EQ(removed, 3);
  EXPECT_EQ(reposed, 4);
  EXPECT_GE(rows, 250);
  const std::string layout = ess::io::readFile(out + "/layout.tsv");
  for (const auto& n : removed_names) EXPECT_EQ(layout.find("\n" + n + "\t"), std::string::npos) << n;
  EXPECT_NE(layout.find("_posed_1"), std::string::npos);
  EXPECT_NE(layout.find("unknown_crate_1"), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(out + "/templates/unknown_crate.obj"));
  EXPECT_TRUE(fs::is_regular_file(out + "/templates/kuka_type1.parts.ini"));  // sidecars travel with the world
  const std::string added = ess::io::readFile(out + "/added.csv");
  EXPECT_EQ(std::count(added.begin(), added.end(), '\n'), 5);  // header + 4 objects
  const std::string rp = ess::io::readFile(out + "/reposed.csv");
  EXPECT_EQ(std::count(rp.begin(), rp.end(), '\n'), 5);
  // The true hall is a valid world without overlaps.
  const auto check = run("check " + out, t);
  EXPECT_EQ(check.status, 0) << check.out << check.err;
}

TEST(EssWorld, CommittedDatasetsMatchTheGenerators) {
  TempDir t;
  for (const char* name : {"factory", "cell", "corridor"}) {
    const std::string out = t / name;
    ASSERT_EQ(run(std::string("builtin ") + name + " --out " + out, t).status, 0);
    EXPECT_EQ(ess::io::readFile(out + "/layout.tsv"), ess::io::readFile(dataset(name) + "/layout.tsv")) << name;
    EXPECT_EQ(ess::io::readFile(out + "/world.ini"), ess::io::readFile(dataset(name) + "/world.ini")) << name;
    for (const auto& e : fs::directory_iterator(out + "/templates")) {
      const std::string committed = dataset(name) + "/templates/" + e.path().filename().string();
      ASSERT_TRUE(fs::exists(committed)) << committed;
      EXPECT_EQ(ess::io::readFile(e.path().string()), ess::io::readFile(committed)) << committed;
    }
  }
}

// The default factory end to end at 0.1 m (about 10 s, ~400 MB of output): label `slow`.
TEST(EssWorldSlow, DefaultFactoryGeneratesAndOpensInOctomapTools) {
  TempDir t;
  const std::string out = t / "factory";
  const auto r = run("generate " + dataset("factory") + " --params " + std::string(ESS_SOURCE_DIR) +
                         "/params/world.ini --no-ply --out " + out + " --summary " + (t / "summary.json"),
                     t);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto m = ess::Json::parse(ess::io::readFile(out + "/manifest.json"));
  const auto& c = *m.find("counts");
  EXPECT_GE(c.at("objects").get<double>(), 250);
  EXPECT_GE(c.at("templates").get<double>(), 37);
  EXPECT_EQ(c.at("footprint_overlaps").get<double>(), 0);
  const auto& cats = *m.find("categories");
  EXPECT_EQ(cats.at("manipulator").get<double>(), 43);
  EXPECT_EQ(cats.at("car_body_holder").get<double>(), 8);
  EXPECT_EQ(cats.at("type_tag_reader").get<double>(), 8);
  EXPECT_EQ(cats.at("lifter").get<double>(), 4);
  EXPECT_EQ(cats.at("filtration_station").get<double>(), 3);
  EXPECT_EQ(cats.at("conveyor").get<double>(), 2);
  const auto& hall = *m.find("hall");
  EXPECT_NEAR(hall.at("x_max_m").get<double>() - hall.at("x_min_m").get<double>(), 50, 2);
  EXPECT_NEAR(hall.at("y_max_m").get<double>() - hall.at("y_min_m").get<double>(), 34, 2);
  EXPECT_EQ(hall.at("height_m").get<double>(), 10);
  // The shell alone fills the floor and roof layers (501 x 341 each at 0.1 m) and the walls.
  EXPECT_GT(c.at("shell_voxels").get<double>(), 2 * 501 * 341 + 2 * (500 + 340) * 99);
  const auto s = ess::Json::parse(ess::io::readFile(t / "summary.json"));
  EXPECT_EQ(s.at("world.objects").get<double>(), c.at("objects").get<double>());
  const std::string conv = "convert_octree " + out + "/world.bt " + (t / "factory.ot") + " >/dev/null 2>&1";
  EXPECT_EQ(std::system(conv.c_str()), 0);
  EXPECT_GT(fs::file_size(t / "factory.ot"), 1000u);
}

namespace {
// A copy of the cell world with world.ini's `key = value` lines replaced (or added to [hall]).
void cellWithHall(const std::string& dst, const std::vector<std::pair<std::string, std::string>>& kv) {
  fs::copy(dataset("cell"), dst, fs::copy_options::recursive);
  std::string ini = ess::io::readFile(dst + "/world.ini");
  for (const auto& [k, v] : kv) {
    const auto at = ini.find("\n" + k + " = ");
    if (at == std::string::npos) {
      ini += k + " = " + v + "\n";
    } else {
      const auto end = ini.find('\n', at + 1);
      ini = ini.substr(0, at + 1) + k + " = " + v + ini.substr(end);
    }
  }
  ess::test::writeText(dst + "/world.ini", ini);
}
}  // namespace
using ess::test::hasPartialDir;

// Issue #11 item 5: an output that is, contains or lies inside the input is refused, and nothing
// of the input is deleted (generate W --out W --force used to delete W's templates/).
TEST(EssWorld, AnOutputOverTheInputIsRefusedAndNothingIsDeleted) {
  TempDir t;
  const std::string w = t / "a/w";
  fs::create_directories(t / "a");
  fs::copy(dataset("cell"), w, fs::copy_options::recursive);
  const std::size_t templates = entriesIn(w + "/templates");
  for (const std::string& out : {w, w + "/out", t / "a"}) {
    for (const std::string& cmd : {"generate " + w + " --out " + out + " --force",
                                   "disturb " + w + " --preset small --out " + out + " --force"}) {
      const auto r = run(cmd, t);
      EXPECT_EQ(r.status, 1) << cmd << ": " << r.err;
      EXPECT_NE(r.err.find("input"), std::string::npos) << cmd << ": " << r.err;
      ASSERT_TRUE(fs::is_directory(w + "/templates")) << cmd;
      EXPECT_EQ(entriesIn(w + "/templates"), templates) << cmd;
      EXPECT_TRUE(fs::is_regular_file(w + "/layout.tsv")) << cmd;
      EXPECT_FALSE(fs::exists(w + "/out")) << cmd;
      EXPECT_FALSE(fs::exists(w + "/manifest.json")) << cmd;
    }
  }
  EXPECT_EQ(entriesIn(w), 3u);  // layout.tsv, world.ini, templates
  EXPECT_FALSE(hasPartialDir(t / "a"));
}

// Issue #11 item 10: SIGINT during generate removes <out>.partial-<pid>; a partial whose process
// is gone (SIGKILL) is removed by the next run for the same output.
TEST(EssWorld, AnInterruptedGenerateLeavesNoPartialDirectory) {
  TempDir t;
  const std::string out = t / "o";
  // The factory (seconds of work, not the cell's half second) so that a loaded machine still finds
  // the generate running when the partial directory appears; wait up to a minute for it.
  const pid_t pid = ess::test::startTool("ess-world", {"generate", dataset("factory"), "--out", out}, t / "gen.log");
  bool seen = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!seen && std::chrono::steady_clock::now() < deadline) {
    seen = hasPartialDir(t.str());
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(seen) << "no partial directory appeared";
  kill(pid, SIGINT);
  EXPECT_EQ(ess::test::waitTool(pid), 128 + SIGINT);
  EXPECT_FALSE(hasPartialDir(t.str())) << ess::test::slurp(t / "gen.log");
  EXPECT_FALSE(fs::exists(out));
  // A stale partial of a dead process (pid 2^22 - 1 is above pid_max's default of 2^22... or dead).
  const std::string stale = out + ".partial-4194303";
  fs::create_directories(stale + "/sub");
  ess::test::writeText(stale + "/sub/x", "x");
  ASSERT_EQ(run("generate " + dataset("cell") + " --out " + out + " --no-ply", t).status, 0);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_FALSE(hasPartialDir(t.str()));
}

// Issue #11 item 13: ground_truth.csv quotes a name holding ',' or '"' (RFC 4180).
TEST(EssWorld, GroundTruthQuotesNamesWithCommas) {
  TempDir t;
  corruptCopy(t / "w", 4, "car,body \"holder\"\t0\t0\t0\t0\t0\t0\tcar_body_holder");
  const auto r = run("disturb " + (t / "w") + " --preset big --out " + (t / "d"), t);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = ess::io::readFile(t / "d/ground_truth.csv");
  EXPECT_NE(csv.find("\n\"car,body \"\"holder\"\"\","), std::string::npos) << csv;
}

// Issue #11 item 16b: check flags a start inside an object (naming it), in a pillar or outside.
TEST(EssWorld, CheckFlagsABadStart) {
  struct Case {
    const char *x, *y, *needle;
  };
  for (const Case c : {Case{"0", "0", "car_body_holder"}, Case{"-7", "5.5", "pillar"}, Case{"30", "0", "outside the hall"}}) {
    TempDir t;
    cellWithHall(t / "w", {{"start_x_m", c.x}, {"start_y_m", c.y}});
    const auto r = run("check " + (t / "w"), t);
    EXPECT_EQ(r.status, 1) << c.needle << ": " << r.out << r.err;
    EXPECT_NE((r.out + r.err).find("start"), std::string::npos) << r.out << r.err;
    EXPECT_NE((r.out + r.err).find(c.needle), std::string::npos) << r.out << r.err;
  }
  TempDir t;
  const auto ok = run("check " + dataset("cell"), t);
  EXPECT_EQ(ok.status, 0) << ok.out << ok.err;
}

// Issue #11 item 15: a grid too large for the machine is refused before allocating it, naming
// the parameter and the size it would need (it used to print only std::bad_alloc).
TEST(EssWorld, AHugeGridNamesTheParameterAndSize) {
  TempDir t;
  cellWithHall(t / "w", {{"x_min_m", "-40000"}, {"x_max_m", "40000"}, {"y_min_m", "-40000"}, {"y_max_m", "40000"}});
  const auto r = run("generate " + (t / "w") + " --out " + (t / "o"), t);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("resolution"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("voxels"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("bad_alloc"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t / "o"));
}
