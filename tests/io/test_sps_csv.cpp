// sps.csv: one schema for ess-plan, ess-offline and ess-planner, read by column name.
#include "ess/common/error.hpp"
#include "ess/io/sps_csv.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

using ess::io::SpsRow;

TEST(SpsCsv, WritesOneSchemaAndReadsItBack) {
  ess::test::TempDir t;
  SpsRow plan;  // an ess-plan row: no mission values
  plan.index = 1;
  plan.phase = "pk";
  plan.xy = {-5.95, -4.45};
  plan.gain = 19557;
  plan.selection_rank = 1;
  plan.cumulative_coverage = 0.17335;
  plan.is_start = true;
  SpsRow scan;  // an ess-offline row
  scan.index = 2;
  scan.phase = "nbs";
  scan.xy = {1.0757, -3.9387};
  scan.path_m = 7.207;
  scan.gain = 510;
  scan.decision_s = 2.5025;
  scan.scan_file = "scans/scan_02.ply";
  scan.part = 3;
  SpsRow skipped;  // an ess-planner row: an SP the navigation could not reach
  skipped.index = 3;
  skipped.phase = "nbs";
  skipped.xy = {2, 3};
  skipped.gain = 80;
  skipped.status = "skipped";
  skipped.reason = "the goal was refused: unreachable, no path";
  const std::string text = ess::io::formatSpsCsv({plan, scan, skipped});
  EXPECT_EQ(text,
            "index,phase,x_m,y_m,path_m,gain,decision_s,scan_file,part,selection_rank,cumulative_coverage,is_start,status,reason\n"
            "1,pk,-5.9500,-4.4500,,19557,,,-1,1,0.173350,yes,,\n"
            "2,nbs,1.0757,-3.9387,7.207,510,2.5025,scans/scan_02.ply,3,,,,,\n"
            "3,nbs,2.0000,3.0000,,80,,,-1,,,,skipped,\"the goal was refused: unreachable, no path\"\n");
  ess::io::writeSpsCsv(t / "sps.csv", {plan, scan, skipped});
  const auto rows = ess::io::readSpsCsv(t / "sps.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[2].status, "skipped");
  EXPECT_EQ(rows[2].reason, "the goal was refused: unreachable, no path");
  EXPECT_TRUE(rows[1].status.empty());
  EXPECT_EQ(rows[0].is_start, true);
  EXPECT_EQ(rows[0].selection_rank, 1);
  EXPECT_FALSE(rows[0].path_m.has_value());
  EXPECT_EQ(rows[0].part, -1);
  EXPECT_EQ(rows[1].phase, "nbs");
  EXPECT_EQ(rows[1].xy, Eigen::Vector2d(1.0757, -3.9387));
  EXPECT_EQ(rows[1].path_m, 7.207);
  EXPECT_EQ(rows[1].gain, 510u);
  EXPECT_EQ(rows[1].scan_file, "scans/scan_02.ply");
  EXPECT_EQ(rows[1].part, 3);
  EXPECT_FALSE(rows[1].is_start.has_value());
}

TEST(SpsCsv, ColumnsAreFoundByName) {
  ess::test::TempDir t;
  ess::test::writeText(t / "a.csv", "y_m,extra,x_m,index\n2.5,whatever,1.5,7\n");
  const auto rows = ess::io::readSpsCsv(t / "a.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].index, 7);
  EXPECT_EQ(rows[0].xy, Eigen::Vector2d(1.5, 2.5));
  EXPECT_TRUE(rows[0].phase.empty());
  EXPECT_FALSE(rows[0].gain.has_value());
}

TEST(SpsCsv, BadFilesAreClearErrors) {
  ess::test::TempDir t;
  ess::test::writeText(t / "old.csv", "order,x_m,y_m\n1,0,0\n");
  try {
    ess::io::readSpsCsv(t / "old.csv");
    FAIL() << "no error";
  } catch (const ess::ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("no column 'index'"), std::string::npos) << e.what();
  }
  ess::test::writeText(t / "bad.csv", "index,x_m,y_m\n1,zero,0\n");
  EXPECT_THROW(ess::io::readSpsCsv(t / "bad.csv"), ess::ParseError);
  EXPECT_THROW(ess::io::readSpsCsv(t / "missing.csv"), ess::IoError);
}

// Issue #11 item 13: text fields holding ',', '"' or a line break are quoted (RFC 4180) and read
// back as they were.
TEST(SpsCsv, QuotesFieldsWithCommasAndQuotes) {
  ess::test::TempDir t;
  SpsRow r;
  r.index = 1;
  r.phase = "pk";
  r.xy = {1, 2};
  r.scan_file = "scans/a,b \"c\"\nd.ply";
  const std::string text = ess::io::formatSpsCsv({r});
  EXPECT_NE(text.find(",\"scans/a,b \"\"c\"\"\nd.ply\","), std::string::npos) << text;
  ess::io::writeSpsCsv(t / "sps.csv", {r, r});
  const auto rows = ess::io::readSpsCsv(t / "sps.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].scan_file, r.scan_file);
  EXPECT_EQ(rows[1].xy, Eigen::Vector2d(1, 2));
  EXPECT_EQ(rows[1].part, -1);
}
