// Marker files (params/markers/*.ini) with bad input: every error names the file and the line.
#include "ess/common/error.hpp"
#include "ess/render/markers.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

using namespace ess;

namespace {

const char* kGood = "[a]\nfamily = tag36h11\nid = 3\nsize_m = 0.16\nx_m = 1\ny_m = 2\nz_m = 1.2\nyaw_deg = 90\n";

/// The ParseError message of reading `text` as a marker file ("" when it reads).
std::string errorOf(const test::TempDir& dir, const std::string& text, int* line = nullptr) {
  const std::string f = dir / "m.ini";
  test::writeText(f, text);
  try {
    render::readMarkerFile(f);
  } catch (const ParseError& e) {
    if (line) *line = e.line();
    EXPECT_EQ(e.file(), f);
    return e.what();
  }
  return {};
}

}  // namespace

TEST(MarkerFileTest, ReadsAGoodFile) {
  test::TempDir dir;
  test::writeText(dir / "m.ini", kGood);
  const auto m = render::readMarkerFile(dir / "m.ini");
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].id, 3);
  EXPECT_NEAR(m[0].pose.translation().y(), 2.0, 1e-12);
  // The face looks along +y (yaw 90): the tag's +z.
  EXPECT_NEAR(m[0].pose.linear().col(2).y(), 1.0, 1e-12);
}

TEST(MarkerFileTest, DuplicateIdNamesTheLineAndTheOtherMarker) {
  test::TempDir dir;
  int line = 0;
  const std::string e = errorOf(dir, std::string(kGood) + "[b]\nid = 3\nx_m = 0\ny_m = 0\nz_m = 1\n", &line);
  EXPECT_NE(e.find("id 3 is also [a]"), std::string::npos) << e;
  EXPECT_EQ(line, 10) << e;
}

TEST(MarkerFileTest, DuplicateIdAcrossTheFilesOfADirectory) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "d");
  test::writeText(dir / "d/1.ini", kGood);
  test::writeText(dir / "d/2.ini", "[other]\nid = 3\nx_m = 0\ny_m = 0\nz_m = 1\n");
  try {
    render::readMarkers(dir / "d");
    FAIL() << "a duplicate id across files was accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("2.ini"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1.ini [a]"), std::string::npos) << e.what();
  }
}

TEST(MarkerFileTest, NonPositiveOrHugeSizeIsAnError) {
  test::TempDir dir;
  for (const char* size : {"0", "-0.1", "50", "abc"}) {
    std::string t = kGood;
    t.replace(t.find("size_m = 0.16"), 13, std::string("size_m = ") + size);
    int line = 0;
    const std::string e = errorOf(dir, t, &line);
    EXPECT_NE(e.find("size_m"), std::string::npos) << size << ": " << e;
    EXPECT_EQ(line, 4) << e;
  }
}

TEST(MarkerFileTest, BadPoseIsAnError) {
  test::TempDir dir;
  // Not a number, not finite, out of range, a missing coordinate, a tilt past vertical.
  const std::pair<std::string, std::string> cases[] = {
      {"x_m = 1", "x_m = nan"}, {"y_m = 2", "y_m = inf"}, {"z_m = 1.2", "z_m = 1.2 m"},
      {"yaw_deg = 90", "yaw_deg = 1e9"}, {"x_m = 1\n", ""}, {"yaw_deg = 90", "yaw_deg = 90\npitch_deg = 95"}};
  for (const auto& [from, to] : cases) {
    std::string t = kGood;
    t.replace(t.find(from), from.size(), to);
    int line = 0;
    const std::string e = errorOf(dir, t, &line);
    EXPECT_FALSE(e.empty()) << "accepted: " << to;
    EXPECT_GT(line, 0) << e;
  }
}

TEST(MarkerFileTest, UnknownKeyAndMissingIdAreErrors) {
  test::TempDir dir;
  EXPECT_NE(errorOf(dir, std::string(kGood) + "sise_m = 0.2\n").find("size_m"), std::string::npos);
  EXPECT_NE(errorOf(dir, "[a]\nx_m = 1\ny_m = 1\nz_m = 1\n").find("lacks its tag id"), std::string::npos);
}

TEST(MarkerFileTest, CommittedMarkerFilesRead) {
  for (const char* w : {"cell", "factory"}) {
    const auto m = render::readMarkers(std::string(ESS_SOURCE_DIR) + "/params/markers/" + w + ".ini");
    EXPECT_GE(m.size(), 4u) << w;
  }
}
