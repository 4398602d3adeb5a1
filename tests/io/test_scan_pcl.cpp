// PCL reads the scan files of ess::io (docs/scan-format.md): the organised grid of ranges and
// intensities with the scanner's pose as the sensor origin and orientation, and the hall-frame
// PLY that exportScanPly writes for viewers.
#include "ess/io/scan_io.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstring>
#include <limits>

using namespace ess;

namespace {
// A 30 x 50 grid (1 deg steps from polar 60 deg, azimuth -25 deg), range 2 + 0.001 i, every 5th cell
// without a return.
io::Scan someScan() {
  io::Scan s;
  s.rows = 30;
  s.cols = 50;
  s.layout = {-25.0, 1.0, 60.0, 1.0};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t r = 0, i = 0; r < s.rows; ++r)
    for (std::size_t c = 0; c < s.cols; ++c, ++i) {
      const double phi = (60.0 + r) * M_PI / 180.0, th = (-25.0 + c) * M_PI / 180.0, d = 2.0 + 0.001 * i;
      if (i % 5 == 0) s.points.emplace_back(nan, nan, nan);
      else s.points.emplace_back(float(d * std::sin(phi) * std::cos(th)), float(d * std::sin(phi) * std::sin(th)), float(d * std::cos(phi)));
      s.intensity.push_back(static_cast<std::uint8_t>(i % 200));
    }
  s.pose = Eigen::Isometry3d::Identity();
  s.pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.pose.translation() = Eigen::Vector3d(3, 4, 1);
  return s;
}
}  // namespace

TEST(ScanPcl, PclReadsTheOrganisedRangeGridAndItsPose) {
  test::TempDir dir;
  const io::Scan s = someScan();
  io::writeScan(dir / "s.pcd", s);

  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  ASSERT_EQ(pcl::io::loadPCDFile(dir / "s.pcd", blob, origin, orientation), 0);
  EXPECT_EQ(blob.width, 50u);
  EXPECT_EQ(blob.height, 30u);
  ASSERT_EQ(blob.fields.size(), 2u);
  EXPECT_EQ(blob.fields[0].name, "range");
  EXPECT_EQ(blob.fields[0].datatype, pcl::PCLPointField::FLOAT32);
  EXPECT_EQ(blob.fields[1].name, "intensity");
  EXPECT_EQ(blob.fields[1].datatype, pcl::PCLPointField::UINT8);
  ASSERT_EQ(blob.point_step, 5u);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    float d;
    std::memcpy(&d, &blob.data[i * blob.point_step + blob.fields[0].offset], 4);
    if (i % 5 == 0) {
      EXPECT_TRUE(std::isnan(d)) << i;
    } else {
      EXPECT_NEAR(d, 2.0 + 0.001 * i, 1e-5) << i;
      EXPECT_EQ(blob.data[i * blob.point_step + blob.fields[1].offset], i % 200) << i;
    }
  }
  EXPECT_NEAR(origin.x(), 3.0, 1e-6);
  EXPECT_NEAR(origin.y(), 4.0, 1e-6);
  EXPECT_NEAR(Eigen::AngleAxisf(orientation).angle(), 0.7, 1e-6);
}

TEST(ScanPcl, TheExportedPlyHoldsTheHallFramePoints) {
  test::TempDir dir;
  const io::Scan s = someScan();
  io::writeScan(dir / "s.pcd", s);
  EXPECT_EQ(io::exportScanPly(dir / "s.pcd", dir / "s.ply"), s.returns());
  pcl::PointCloud<pcl::PointXYZI> c;
  ASSERT_EQ(pcl::io::loadPLYFile(dir / "s.ply", c), 0);
  const auto want = io::readScanPoints(dir / "s.pcd").points;  // the file's pose
  ASSERT_EQ(c.size(), want.size());
  ASSERT_EQ(c.size(), s.returns());
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_EQ(c[k].x, want[k].x()) << k;
    EXPECT_EQ(c[k].z, want[k].z()) << k;
  }
  EXPECT_EQ(c[0].intensity, 1.0f);  // cell 1 (cell 0 has no return)
  // At another pose (a registered one): moved by it.
  Eigen::Isometry3d other = s.pose;
  other.translation().z() += 0.5;
  io::exportScanPly(dir / "s.pcd", dir / "moved.ply", &other);
  pcl::PointCloud<pcl::PointXYZ> m;
  ASSERT_EQ(pcl::io::loadPLYFile(dir / "moved.ply", m), 0);
  ASSERT_EQ(m.size(), c.size());
  EXPECT_NEAR(m[3].z - c[3].z, 0.5, 1e-5);
}
