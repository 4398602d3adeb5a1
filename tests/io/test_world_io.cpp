#include "ess/common/error.hpp"
#include "ess/io/mesh_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/world/primitives.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>

using namespace ess;

namespace {
const char* kIni = "[hall]\nx_min_m = 0\nx_max_m = 10\ny_min_m = 0\ny_max_m = 8\nheight_m = 5\n"
                   "pillars_x_m = 5\npillars_y_m = 6\nstart_x_m = 1\nstart_y_m = 1\n";
const char* kHeader = "Node name\tX [m]\tY [m]\tZ [m]\tRX [rad]\tRY [rad]\tRZ [rad]\tFilename\n";

void makeWorld(const test::TempDir& d, const std::string& rows, const std::string& ini = kIni) {
  std::filesystem::create_directories(d / "templates");
  test::writeText(d / "world.ini", ini);
  test::writeText(d / "layout.tsv", std::string(kHeader) + rows);
  io::writeObj(d / "templates/box.obj", world::prim::boxMinMax({-0.5, -0.5, 0}, {0.5, 0.5, 1}), "category: closet");
}

void expectParseError(const test::TempDir& d, const std::string& file, int line, const std::string& needle) {
  try {
    io::loadWorld(d.str());
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), d / file) << e.what();
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(WorldIo, LoadsAWorldDirectory) {
  test::TempDir d;
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\nb\t4\t2\t0\t0\t0\t1.0\tbox.obj\n");
  const auto w = io::loadWorld(d.str());
  EXPECT_EQ(w.layout.objects.size(), 2u);
  ASSERT_EQ(w.templates.size(), 1u);
  EXPECT_EQ(w.templates.at("box").category, "closet");
  EXPECT_DOUBLE_EQ(w.hall.x_max_m, 10);
  ASSERT_EQ(w.hall.pillars.size(), 1u);
  EXPECT_EQ(w.hall.pillars[0], Eigen::Vector2d(5, 6));
}

TEST(WorldIo, HallIniRoundTrip) {
  test::TempDir d;
  world::HallConfig h;
  h.pillars = {{1, 2}, {-3, 4.5}};
  h.start_xy = {-20, -10};
  io::writeHallIni(d / "w.ini", h, "test");
  const auto back = io::readHallIni(d / "w.ini");
  EXPECT_EQ(back.pillars, h.pillars);
  EXPECT_EQ(back.start_xy, h.start_xy);
  EXPECT_EQ(back.x_min_m, h.x_min_m);
  EXPECT_EQ(back.height_m, h.height_m);
}

TEST(WorldIo, UnknownTemplateNamesLayoutLine) {
  test::TempDir d;
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\nb\t4\t2\t0\t0\t0\t0\tnot_there\n");
  expectParseError(d, "layout.tsv", 3, "unknown template 'not_there'");
}

TEST(WorldIo, BadLayoutRowNamesLayoutLine) {
  test::TempDir d;
  makeWorld(d, "a\t2\t2\t0\t0\t0\tbox\n");
  expectParseError(d, "layout.tsv", 2, "expected 8 columns");
}

TEST(WorldIo, UnreadableTemplateNamesTheMeshFile) {
  test::TempDir d;
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbroken\n");
  test::writeText(d / "templates/broken.obj", "v 0 0 0\nv 1 x 0\n");
  expectParseError(d, "templates/broken.obj", 2, "not a number");
  test::writeText(d / "templates/broken.obj", "# empty\n");
  expectParseError(d, "templates/broken.obj", 0, "no usable triangle");
}

TEST(WorldIo, BadIni) {
  test::TempDir d;
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n", "[hall]\nx_min_m = 0\nx_max_m = ten\ny_min_m = 0\ny_max_m = 8\n");
  expectParseError(d, "world.ini", 3, "x_max_m = 'ten' is not a number");
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n", "[hall]\nx_min_m = 0\ny_min_m = 0\ny_max_m = 8\n");
  expectParseError(d, "world.ini", 0, "lacks the required key 'x_max_m'");
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n", "[hall]\nx_min_m = 0\nx_max_m = 10\ny_min_m = 0\ny_max_m = 8\npillars_x_m = 1 2\npillars_y_m = 1\n");
  expectParseError(d, "world.ini", 2, "differ in length");
  // Typos and values with units are errors, not silent defaults (a hostile or careless world.ini).
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n", "[hall]\nx_min_m = 0\nx_max_m = 10\ny_min_m = 0\ny_max_m = 8\nheigth_m = 3\n");
  expectParseError(d, "world.ini", 6, "unknown key 'heigth_m' in [hall] (did you mean 'height_m'?)");
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n", "[hall]\nx_min_m = 0\nx_max_m = 10\ny_min_m = 0\ny_max_m = 8\nheight_m = 3 ft\n");
  expectParseError(d, "world.ini", 6, "height_m = '3 ft' is not a number");
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n", "[hall]\nx_min_m = 0\nx_max_m = 0x10\ny_min_m = 0\ny_max_m = 8\n");
  expectParseError(d, "world.ini", 3, "is not a decimal number");
  std::filesystem::remove(d / "world.ini");
  EXPECT_THROW(io::loadWorld(d.str()), IoError);
}

// Issue #17: a template's sidecar templates/<name>.parts.ini declares its fixed base.
TEST(WorldIo, TemplatePartsSidecarIsReadAndABadKeyNamesItsLine) {
  test::TempDir d;
  makeWorld(d, "a\t2\t2\t0\t0\t0\t0\tbox\n");
  EXPECT_FALSE(io::loadWorld(d.str()).templates.at("box").parts.articulated());
  world::TemplateParts p;
  p.base_max_z_m = 0.4;
  p.reach_m = 1.5;
  io::writeTemplateParts(d / "templates/box.parts.ini", p, "box");
  const auto w = io::loadWorld(d.str());
  EXPECT_TRUE(w.templates.at("box").parts.articulated());
  EXPECT_DOUBLE_EQ(w.templates.at("box").parts.base_max_z_m, 0.4);
  EXPECT_DOUBLE_EQ(w.templates.at("box").parts.reach_m, 1.5);
  test::writeText(d / "templates/box.parts.ini", "[parts]\nbase_max_z_m = 0.4\nbase_top = 3\n");
  expectParseError(d, "templates/box.parts.ini", 3, "base_top");
}
