#include "ess/common/error.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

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

// Found by fuzzing (tests/fuzz/regressions/cloud): an ASCII label of 4.4e45 was cast to int32
// (undefined behaviour); a fractional label was silently truncated.
TEST(CloudIo, ALabelThatIsNotA32BitIntegerIsAParseError) {
  test::TempDir dir;
  const std::string head = "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\nWIDTH 2\n"
                           "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3 7\n";
  for (const char* label : {"4444444444444444444444444444444444444444444441", "2.5", "-2147483649"}) {
    test::writeText(dir / "l.pcd", head + "4 5 6 " + label + "\n");
    try {
      io::readCloud(dir / "l.pcd");
      ADD_FAILURE() << label << " accepted";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find("label of point 1 is not a 32-bit integer"), std::string::npos) << e.what();
    }
  }
  test::writeText(dir / "ok.pcd", head + "4 5 6 -2147483648\n");
  EXPECT_EQ(io::readCloud(dir / "ok.pcd").labels[1], -2147483648);
  test::writeText(dir / "l.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                 "property float z\nproperty float object_id\nend_header\n0 0 0 1e20\n");
  EXPECT_THROW(io::readCloud(dir / "l.ply"), ParseError);
  // Binary records whose label field is a float (the record decoder of the scans, too).
  std::string bin = "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA binary\n";
  const float rec[4] = {1, 2, 3, 5.76461e17f};
  bin.append(reinterpret_cast<const char*>(rec), sizeof rec);
  test::writeText(dir / "b.pcd", bin);
  try {
    io::readCloud(dir / "b.pcd");
    ADD_FAILURE() << "a float label of 5.8e17 accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("the label of point 0 is not a 32-bit integer"), std::string::npos) << e.what();
  }
}

namespace {

// 200000 points: more than one decoding chunk (65536 records of 16 bytes) and more than the first
// header read (64 KiB), so records straddle every buffer boundary.
void bigScan(std::vector<Eigen::Vector3f>& pts, std::vector<std::int32_t>& labels) {
  for (int i = 0; i < 200000; ++i) {
    pts.emplace_back(0.001f * static_cast<float>(i % 1000), -0.25f * static_cast<float>(i / 1000), 1.5f + 1e-6f * i);
    labels.push_back(i % 11 - 1);
  }
}

Eigen::Isometry3d somePose() {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(-1.5, 2.25, 1.0);
  return pose;
}

}  // namespace

TEST(ScanIo, ReadScanPointsMatchesReadScanWithoutLabels) {
  test::TempDir dir;
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::int32_t> labels;
  bigScan(pts, labels);
  const auto pose = somePose();
  for (const std::string name : {"s.ply", "s.pcd"}) {
    io::legacy::writeScan(dir / name, pts, labels, pose, {{"sensor", "test"}});
    const io::legacy::ScanData all = io::legacy::readScan(dir / name);
    EXPECT_EQ(all.points_world, pts) << name;
    EXPECT_EQ(all.labels, labels) << name;
    const io::legacy::ScanPoints p = io::legacy::readScanPoints(dir / name);
    EXPECT_EQ(p.points, pts) << name;
    EXPECT_EQ(p.points_in_file, pts.size()) << name;
    EXPECT_LT((p.sensor_pose_world.matrix() - pose.matrix()).cwiseAbs().maxCoeff(), 1e-12) << name;
    // A filter sees every point in file order and keeps what it accepts.
    std::size_t calls = 0;
    const io::legacy::ScanPoints k = io::legacy::readScanPoints(dir / name, [&](const Eigen::Vector3f& q) {
      EXPECT_EQ(q, pts[calls]);
      ++calls;
      return q.x() < 0.1f;
    });
    std::vector<Eigen::Vector3f> want;
    for (const auto& q : pts)
      if (q.x() < 0.1f) want.push_back(q);
    EXPECT_EQ(calls, pts.size()) << name;
    EXPECT_EQ(k.points, want) << name;
    EXPECT_EQ(k.points_in_file, pts.size()) << name;
  }
  io::legacy::writeScan(dir / "e.ply", {}, {}, pose);
  EXPECT_TRUE(io::legacy::readScanPoints(dir / "e.ply").points.empty());
  EXPECT_EQ(io::legacy::readScanPoints(dir / "e.ply").points_in_file, 0u);
}

TEST(ScanIo, LongHeadersAndOtherVertexLayoutsAreRead) {
  test::TempDir dir;
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::int32_t> labels;
  bigScan(pts, labels);
  // A header longer than the first read (meta lines of 100 kB in all).
  std::map<std::string, std::string> meta;
  for (int i = 0; i < 1000; ++i) meta["key" + std::to_string(i)] = std::string(90, 'a' + i % 26);
  for (const std::string name : {"m.ply", "m.pcd"}) {
    io::legacy::writeScan(dir / name, pts, labels, somePose(), meta);
    const io::legacy::ScanData s = io::legacy::readScan(dir / name);
    EXPECT_EQ(s.meta, meta) << name;
    EXPECT_EQ(s.points_world, pts) << name;
    EXPECT_EQ(s.labels, labels) << name;
    EXPECT_EQ(io::legacy::readScanPoints(dir / name).points, pts) << name;
  }
  // Doubles, a leading byte property and the label before x (the general decoder), CRLF header.
  std::string ply = "ply\r\nformat binary_little_endian 1.0\r\ncomment sensor_pose 1 2 3 0 0 0 1\r\n"
                    "element vertex 100000\r\nproperty uchar flags\r\nproperty int object_id\r\nproperty double x\r\n"
                    "property double y\r\nproperty double z\r\nend_header\r\n";
  for (int i = 0; i < 100000; ++i) {
    char r[29];
    const std::uint8_t flags = 7;
    const std::int32_t label = i % 3;
    const double xyz[3] = {0.5 * i, -1.0, 1e-3 * i};
    std::memcpy(r, &flags, 1);
    std::memcpy(r + 1, &label, 4);
    std::memcpy(r + 5, xyz, 24);
    ply.append(r, 29);
  }
  test::writeText(dir / "d.ply", ply);
  const io::legacy::ScanData d = io::legacy::readScan(dir / "d.ply");
  ASSERT_EQ(d.points_world.size(), 100000u);
  EXPECT_EQ(d.points_world[12345], Eigen::Vector3f(0.5f * 12345, -1.f, static_cast<float>(1e-3 * 12345)));
  EXPECT_EQ(d.labels[12345], 12345 % 3);
  EXPECT_LT((d.sensor_pose_world.translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  EXPECT_EQ(io::legacy::readScanPoints(dir / "d.ply").points, d.points_world);
}

TEST(ScanIo, ReadScanPointsKeepsEveryValidationOfReadScan) {
  test::TempDir dir;
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::int32_t> labels;
  bigScan(pts, labels);
  for (const std::string name : {"t.ply", "t.pcd"}) {
    io::legacy::writeScan(dir / name, pts, labels, somePose());
    const std::string full = test::slurp(dir / name);
    // Truncated data.
    test::writeText(dir / name, full.substr(0, full.size() - 5));
    for (int which = 0; which < 2; ++which) {
      try {
        if (which == 0) io::legacy::readScan(dir / name);
        else io::legacy::readScanPoints(dir / name, [](const Eigen::Vector3f&) { return true; });
        ADD_FAILURE() << name << " accepted";
      } catch (const ParseError& e) {
        EXPECT_NE(std::string(e.what()).find(dir / name), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
      }
    }
    // A non-finite point far into the data (in a later chunk), also when a filter would drop it.
    std::string bad = full;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(&bad[full.size() - 16 * 1000 + 4], &nan, 4);  // point 199000, y
    test::writeText(dir / name, bad);
    EXPECT_THROW(io::legacy::readScan(dir / name), ParseError) << name;
    EXPECT_THROW(io::legacy::readScanPoints(dir / name), ParseError) << name;
    try {
      io::legacy::readScanPoints(dir / name, [](const Eigen::Vector3f&) { return false; });
      ADD_FAILURE() << name << " accepted";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find("point 199000 is not finite"), std::string::npos) << e.what();
    }
    // Inside the header; empty.
    test::writeText(dir / name, full.substr(0, 40));
    EXPECT_THROW(io::legacy::readScanPoints(dir / name), ParseError) << name;
    test::writeText(dir / name, "");
    EXPECT_THROW(io::legacy::readScanPoints(dir / name), ParseError) << name;
  }
  // The pose is required even though readScanPoints does not need it for the points.
  test::writeText(dir / "np.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
                                  "property float y\nproperty float z\nproperty int object_id\nend_header\n");
  EXPECT_THROW(io::legacy::readScanPoints(dir / "np.ply"), ParseError);
  test::writeText(dir / "asc.ply", "ply\nformat ascii 1.0\ncomment sensor_pose 0 0 0 0 0 0 1\nelement vertex 0\n"
                                   "property float x\nproperty float y\nproperty float z\nend_header\n");
  EXPECT_THROW(io::legacy::readScanPoints(dir / "asc.ply"), ParseError);
  EXPECT_THROW(io::legacy::readScanPoints(dir / "missing.ply"), IoError);
  EXPECT_THROW(io::legacy::readScanPoints(dir / "x.xyz"), IoError);
  EXPECT_THROW(io::legacy::readScanPoints(dir.str()), IoError);  // a directory: no extension
}
