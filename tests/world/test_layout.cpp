#include "ess/common/error.hpp"
#include "ess/world/layout.hpp"

#include <gtest/gtest.h>

#include <sstream>

using namespace ess::world;

namespace {
const char* kHeader = "Node name\tX [m]\tY [m]\tZ [m]\tRX [rad]\tRY [rad]\tRZ [rad]\tFilename\n";

Layout parse(const std::string& text) {
  std::istringstream in(text);
  return parseLayout(in, "test.tsv");
}

// Expects a ParseError naming test.tsv and `line`, whose message contains `needle`.
void expectError(const std::string& text, int line, const std::string& needle) {
  try {
    parse(text);
    FAIL() << "no error for:\n" << text;
  } catch (const ess::ParseError& e) {
    EXPECT_EQ(e.file(), "test.tsv");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    const std::string prefix = line > 0 ? "test.tsv:" + std::to_string(line) + ": " : "test.tsv: ";
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
  }
}
}  // namespace

TEST(Layout, ParsesTheFigA3Rows) {
  const std::string text = std::string(kHeader) +
                           "kuka_type2_6\t13.776\t8.4221\t0\t0\t0\t1.5708\tkuka_type2\n"
                           "kuka_type6_1\t-8.8134\t-5.6674\t0\t0\t0\t0.7854\tkuka_type6\n";
  const Layout l = parse(text);
  ASSERT_EQ(l.objects.size(), 2u);
  EXPECT_EQ(l.objects[0].name, "kuka_type2_6");
  EXPECT_DOUBLE_EQ(l.objects[0].xyz.x(), 13.776);
  EXPECT_DOUBLE_EQ(l.objects[0].rpy.z(), 1.5708);
  EXPECT_EQ(l.objects[1].filename, "kuka_type6");
  EXPECT_EQ(l.objects[1].line, 3);
  EXPECT_EQ(l.find("kuka_type6_1"), 1);
}

TEST(Layout, AcceptsSpacesCommentsAndUnitlessHeader) {
  const Layout l = parse("# a comment\nNode name  X  Y  Z  RX  RY  RZ  Filename\n\n"
                         "a 1 2 0 0 0 0 closet.obj\n# skipped\nb 3 4 0 0 0 0.5 closet\n");
  ASSERT_EQ(l.objects.size(), 2u);
  EXPECT_EQ(templateStem(l.objects[0].filename), "closet");
  EXPECT_EQ(templateStem("dir/x.PLY"), "x");
}

TEST(Layout, WriteThenParseRoundTrips) {
  Layout l;
  LayoutObject o;
  o.name = "x";
  o.xyz = {1.25, -3.5, 0};
  o.rpy = {0, 0, -1.5708};
  o.filename = "lifter";
  l.objects.push_back(o);
  std::stringstream s;
  writeLayout(s, l);
  const Layout back = parseLayout(s, "mem");
  ASSERT_EQ(back.objects.size(), 1u);
  EXPECT_EQ(back.objects[0].xyz, o.xyz);
  EXPECT_EQ(back.objects[0].rpy, o.rpy);
}

TEST(LayoutErrors, MissingHeader) { expectError("a 1 2 0 0 0 0 closet\n", 1, "header"); }
TEST(LayoutErrors, EmptyFile) { expectError("", 0, "empty"); }
TEST(LayoutErrors, WrongColumnCount) {
  expectError(std::string(kHeader) + "a\t1\t2\t0\t0\t0\t0\tcloset\nb\t1\t2\t0\t0\t0\tcloset\n", 3,
              "expected 8 columns");
}
TEST(LayoutErrors, TooManyColumns) {
  expectError(std::string(kHeader) + "a 1 2 0 0 0 0 closet extra\n", 2, "found 9");
}
TEST(LayoutErrors, NonNumber) {
  expectError(std::string(kHeader) + "a\t1\tabc\t0\t0\t0\t0\tcloset\n", 2, "column Y: 'abc' is not a number");
}
TEST(LayoutErrors, TrailingGarbageInNumber) {
  expectError(std::string(kHeader) + "a\t1m\t2\t0\t0\t0\t0\tcloset\n", 2, "column X");
}
TEST(LayoutErrors, NaN) {
  expectError(std::string(kHeader) + "a\t1\t2\t0\t0\t0\tnan\tcloset\n", 2, "column RZ: 'nan' is not finite");
}
TEST(LayoutErrors, Infinity) {
  expectError(std::string(kHeader) + "a\tinf\t2\t0\t0\t0\t0\tcloset\n", 2, "not finite");
}
TEST(LayoutErrors, DuplicateName) {
  expectError(std::string(kHeader) + "a 1 2 0 0 0 0 closet\nb 1 2 0 0 0 0 closet\na 5 5 0 0 0 0 closet\n", 4,
              "duplicate object name 'a'");
}

// Issue #11 item 15: a layout exported by a spreadsheet starts with a UTF-8 BOM.
TEST(Layout, AcceptsAUtf8ByteOrderMark) {
  const Layout l = parse(std::string("\xEF\xBB\xBF") + kHeader + "a\t1\t2\t0\t0\t0\t0\tbox\n");
  ASSERT_EQ(l.objects.size(), 1u);
  EXPECT_EQ(l.objects[0].name, "a");
}
