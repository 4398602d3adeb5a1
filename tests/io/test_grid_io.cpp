#include "ess/common/error.hpp"
#include "ess/io/grid_io.hpp"
#include "ess/world/primitives.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

using namespace ess;

namespace {
world::VoxelGrid sampleGrid() {
  world::Aabb b;
  b.extend(Eigen::Vector3d(-2.0, -1.5, 0.0));
  b.extend(Eigen::Vector3d(3.0, 2.0, 2.5));
  world::VoxelGrid g(world::GridGeometry::covering(b, 0.1));
  world::voxelizeSurface(world::prim::boxMinMax({-1.03, -0.77, 0}, {1.52, 1.11, 1.9}), g);
  world::voxelizeSurface(world::prim::cylinderZ(0.4, 0, 2.2, 2.2, 1.2, 24), g);
  return g;
}
}  // namespace

TEST(GridIo, RleGridRoundTrip) {
  test::TempDir dir;
  const auto g = sampleGrid();
  io::writeGrid(dir / "g.grid", g);
  const auto back = io::readGrid(dir / "g.grid");
  EXPECT_EQ(back.geometry().size, g.geometry().size);
  EXPECT_TRUE(back.geometry().origin.isApprox(g.geometry().origin));
  EXPECT_EQ(back.data(), g.data());
  test::writeText(dir / "bad.grid", "ESSGRID 1\norigin 0 0 0\nresolution 0.1\nsize 10 10 10\nencoding rle-u8-u32\ndata\n");
  EXPECT_THROW(io::readGrid(dir / "bad.grid"), ParseError);
}

TEST(GridIo, OctomapBtReloadsWithTheSameOccupiedVoxels) {
  test::TempDir dir;
  const auto g = sampleGrid();
  const std::size_t n = io::writeOctomapBt(dir / "w.bt", g);
  EXPECT_EQ(n, g.countOccupied());
  const auto back = io::readOctomapBtIntoGrid(dir / "w.bt", g.geometry());
  EXPECT_EQ(back.data(), g.data());
  // OctoMap's own reader: every voxel centre is occupied in the tree, and nothing else is.
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(dir / "w.bt"));
  std::size_t occupied_volume_voxels = 0;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it)
    if (tree.isNodeOccupied(*it)) {
      const double s = it.getSize() / 0.1;
      occupied_volume_voxels += static_cast<std::size_t>(std::lround(s * s * s));
    }
  EXPECT_EQ(occupied_volume_voxels, g.countOccupied());
  for (const auto& v : g.occupiedVoxels()) {
    const auto c = g.geometry().center(v);
    const auto* node = tree.search(c.x(), c.y(), c.z());
    ASSERT_NE(node, nullptr);
    ASSERT_TRUE(tree.isNodeOccupied(node));
  }
}

TEST(GridIo, GridMapPgmAndYaml) {
  test::TempDir dir;
  world::Grid2D m;
  m.width = 4;
  m.height = 3;
  m.resolution = 0.1;
  m.origin = {-1, 2};
  m.cells.assign(12, 0);
  m.at(0, 2) = 1;  // top-left in the image
  io::writeGridMap(dir / "p.pgm", dir / "p.yaml", m);
  std::ifstream in(dir / "p.pgm", std::ios::binary);
  std::string magic, comment;
  int w, h, maxv;
  in >> magic;
  in.ignore();
  std::getline(in, comment);
  in >> w >> h >> maxv;
  in.ignore();
  std::vector<unsigned char> px(12);
  in.read(reinterpret_cast<char*>(px.data()), 12);
  EXPECT_EQ(magic, "P5");
  EXPECT_EQ(w, 4);
  EXPECT_EQ(h, 3);
  EXPECT_EQ(px[0], 0);
  EXPECT_EQ(px[1], 254);
  std::ifstream y(dir / "p.yaml");
  std::string text((std::istreambuf_iterator<char>(y)), {});
  EXPECT_NE(text.find("origin: [-1, 2, 0.0]"), std::string::npos) << text;
}
