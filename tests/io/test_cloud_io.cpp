#include "ess/common/error.hpp"
#include "ess/io/cloud_io.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

using namespace ess;

TEST(CloudIo, PcdAndPlyRoundTripWithLabels) {
  test::TempDir dir;
  world::LabeledCloud c;
  for (int i = 0; i < 1000; ++i) {
    c.points.emplace_back(0.001f * i, -0.5f * i, 3.25f);
    c.labels.push_back(i % 7 - 1);
  }
  io::writePcd(dir / "c.pcd", c);
  io::writeCloudPly(dir / "c.ply", c);
  for (const auto& f : {dir / "c.pcd", dir / "c.ply"}) {
    const auto back = io::readCloud(f);
    ASSERT_EQ(back.size(), c.size()) << f;
    EXPECT_EQ(back.points, c.points);
    EXPECT_EQ(back.labels, c.labels);
  }
}

TEST(CloudIo, ReadsAsciiPcdWithoutLabels) {
  test::TempDir dir;
  test::writeText(dir / "a.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n"
                                 "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  const auto c = io::readCloud(dir / "a.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(c.labels[0], -1);
}

TEST(CloudIo, RejectsBadClouds) {
  test::TempDir dir;
  EXPECT_THROW(io::readCloud(dir / "none.pcd"), IoError);
  test::writeText(dir / "short.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\n"
                                     "HEIGHT 1\nPOINTS 5\nDATA binary\n0123");
  EXPECT_THROW(io::readCloud(dir / "short.pcd"), ParseError);
  test::writeText(dir / "noxyz.pcd", "VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 0\nDATA ascii\n");
  EXPECT_THROW(io::readCloud(dir / "noxyz.pcd"), ParseError);
  test::writeText(dir / "junk.pcd", "hello world\n");
  EXPECT_THROW(io::readCloud(dir / "junk.pcd"), ParseError);
}
