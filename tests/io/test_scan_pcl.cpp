// PCL reads the scan files of ess::io (docs/scan-format.md) as organised clouds in the scanner
// frame with the scanner's pose as the sensor origin and orientation.
#include "ess/io/scan_io.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <limits>

using namespace ess;

TEST(ScanPcl, PclReadsTheOrganisedGridAndItsPose) {
  test::TempDir dir;
  io::Scan s;
  s.rows = 30;
  s.cols = 50;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < s.rows * s.cols; ++i) {
    if (i % 5 == 0) s.points.emplace_back(nan, nan, nan);
    else s.points.emplace_back(0.001f * i, -2.0f + 0.0007f * i, 1.5f);
    s.intensity.push_back(static_cast<std::uint8_t>(i % 200));
  }
  s.pose = Eigen::Isometry3d::Identity();
  s.pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.pose.translation() = Eigen::Vector3d(3, 4, 1);
  io::writeScan(dir / "s.pcd", s);

  pcl::PointCloud<pcl::PointXYZ> c;
  ASSERT_EQ(pcl::io::loadPCDFile(dir / "s.pcd", c), 0);
  EXPECT_EQ(c.width, 50u);
  EXPECT_EQ(c.height, 30u);
  EXPECT_FALSE(c.is_dense);
  ASSERT_EQ(c.size(), s.points.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i % 5 == 0) {
      EXPECT_TRUE(std::isnan(c[i].x)) << i;
    } else {
      EXPECT_EQ(c[i].x, s.points[i].x()) << i;
      EXPECT_EQ(c[i].y, s.points[i].y()) << i;
    }
  }
  EXPECT_NEAR(c.sensor_origin_.x(), 3.0, 1e-6);
  EXPECT_NEAR(c.sensor_origin_.y(), 4.0, 1e-6);
  EXPECT_NEAR(Eigen::AngleAxisf(c.sensor_orientation_).angle(), 0.7, 1e-6);
  // The generic reader sees the 8-bit intensity.
  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPCDFile(dir / "s.pcd", blob), 0);
  ASSERT_EQ(blob.fields.size(), 4u);
  EXPECT_EQ(blob.fields[3].name, "intensity");
  EXPECT_EQ(blob.fields[3].datatype, pcl::PCLPointField::UINT8);
  EXPECT_EQ(static_cast<int>(blob.data[7 * blob.point_step + blob.fields[3].offset]), 7);
}
