// The one PLY and the one PCD codec of ess::io, through every reader that uses them: meshes,
// clouds and scans read each other's files, and a bad header is an error naming the file.
#include "ess/common/error.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/mesh_io.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "ess/world/primitives.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <functional>

using namespace ess;

namespace {
world::LabeledCloud someCloud() {
  world::LabeledCloud c;
  for (int i = 0; i < 1000; ++i) {
    c.points.emplace_back(0.1f * i, -0.5f * i, 1e-3f * i);
    c.labels.push_back(i % 7 - 1);
  }
  return c;
}
void expectErrorNaming(const std::string& path, const std::function<void()>& read, const std::string& what) {
  try {
    read();
    ADD_FAILURE() << path << " accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Codec, CloudsAndScansShareTheirFiles) {
  test::TempDir dir;
  const auto c = someCloud();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(1, 2, 3);
  for (const std::string ext : {"ply", "pcd"}) {
    // A scan read as a cloud, and a cloud written with a pose-less header read as a cloud.
    io::legacy::writeScan(dir / ("s." + ext), c.points, c.labels, pose, {{"k", "v w"}});
    const auto as_cloud = io::readCloud(dir / ("s." + ext));
    EXPECT_EQ(as_cloud.points, c.points) << ext;
    EXPECT_EQ(as_cloud.labels, c.labels) << ext;
    const auto s = io::legacy::readScan(dir / ("s." + ext));
    EXPECT_EQ(s.meta.at("k"), "v w");
    EXPECT_EQ(s.points_world, c.points);
  }
  // PCD clouds have a neutral VIEWPOINT: a valid scan at the origin.
  io::writePcd(dir / "c.pcd", c);
  const auto s = io::legacy::readScan(dir / "c.pcd");
  EXPECT_TRUE(s.sensor_pose_world.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(s.labels, c.labels);
}

TEST(Codec, GeneralLayoutsAsciiAndOrder) {
  test::TempDir dir;
  // ascii PLY cloud, the vertices after another element, labels as 'label'.
  test::writeText(dir / "a.ply", "ply\nformat ascii 1.0\ncomment x\nelement camera 1\nproperty float f\n"
                                 "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                                 "property int label\nend_header\n7\n1 2 3 4\n5 6 7 8\n");
  const auto a = io::readCloud(dir / "a.ply");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a.points[1], Eigen::Vector3f(5, 6, 7));
  EXPECT_EQ(a.labels[1], 8);
  // ascii PCD with a field of COUNT 3 before x y z: the values of x y z are found after it.
  test::writeText(dir / "n.pcd", "FIELDS n x y z\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 3 1 1 1\nPOINTS 1\nDATA ascii\n0 0 1 9 8 7\n");
  EXPECT_EQ(io::readCloud(dir / "n.pcd").points, std::vector<Eigen::Vector3f>{Eigen::Vector3f(9, 8, 7)});
  // A mesh round trip with per-face labels, read as a mesh and its vertices as a cloud.
  const world::Mesh m = world::prim::boxMinMax(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3));
  std::vector<std::int32_t> labels(m.faces.size(), 4);
  io::writePly(dir / "m.ply", m, &labels);
  const auto back = io::readMesh(dir / "m.ply");
  EXPECT_EQ(back.vertices.size(), m.vertices.size());
  EXPECT_EQ(back.faces.size(), m.faces.size());
  EXPECT_EQ(io::readCloud(dir / "m.ply").size(), m.vertices.size());
}

TEST(Codec, BadHeadersNameTheFile) {
  test::TempDir dir;
  const std::string ply = dir / "bad.ply", pcd = dir / "bad.pcd";
  const std::vector<std::function<void(const std::string&)>> ply_readers = {
      [](const std::string& f) { io::readMesh(f); }, [](const std::string& f) { io::readCloud(f); },
      [](const std::string& f) { io::legacy::readScan(f); }};
  const auto pcd_readers = std::vector<std::function<void(const std::string&)>>(ply_readers.begin() + 1, ply_readers.end());
  auto each = [](const std::string& path, const std::vector<std::function<void(const std::string&)>>& readers) {
    return [path, readers](const std::string& text, const std::string& what) {
      test::writeText(path, text);
      for (const auto& r : readers) expectErrorNaming(path, [&] { r(path); }, what);
    };
  };
  const auto all_ply = each(ply, ply_readers), all_pcd = each(pcd, pcd_readers);
  all_ply("plx\n", "not a PLY");
  all_ply("ply\nformat binary_big_endian 1.0\nend_header\n", "unsupported PLY format");
  all_ply("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "bad element count");
  all_ply("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "property before any element");
  all_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n", "unknown PLY type");
  all_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "no end_header");
  all_ply("ply\nelement vertex 0\nend_header\n", "no format line");
  all_ply("ply\nformat ascii 1.0\nwhat is this\nend_header\n", "unexpected PLY header keyword");
  all_pcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 0\nDATA binary\n", "consistent FIELDS");
  all_pcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 x\nTYPE F F F\nPOINTS 0\nDATA binary\n", "bad SIZE");
  all_pcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 0\n", "no DATA");
  all_pcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 0\nDATA binary_compressed\n", "unsupported PCD DATA");
  all_pcd("VERSION 0.7\nFIELDS x y q\nSIZE 4 4 4\nTYPE F F F\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA binary\n", "no x y z");
  all_pcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F X\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA binary\n",
          "unsupported PCD field");
  all_pcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA binary\nabc",
          "truncated");
}
