#include "ess/io/grid_io.hpp"

#include "ess/common/error.hpp"

#include <octomap/OcTree.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace ess::io {

void writeGrid(const std::string& path, const world::VoxelGrid& grid) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw IoError(path + ": cannot write");
  const auto& g = grid.geometry();
  std::fprintf(f,
               "ESSGRID 1\norigin %.9g %.9g %.9g\nresolution %.9g\nsize %d %d %d\n"
               "encoding rle-u8-u32 x-fastest\ndata\n",
               g.origin.x(), g.origin.y(), g.origin.z(), g.resolution, g.size.x(), g.size.y(), g.size.z());
  // Runs of (value: u8, length: u32 little endian).
  const auto& d = grid.data();
  std::vector<char> out;
  for (std::size_t i = 0; i < d.size();) {
    std::size_t j = i;
    while (j < d.size() && d[j] == d[i] && j - i < 0xffffffffu) ++j;
    const std::uint32_t len = static_cast<std::uint32_t>(j - i);
    out.push_back(static_cast<char>(d[i]));
    char b[4];
    std::memcpy(b, &len, 4);
    out.insert(out.end(), b, b + 4);
    i = j;
  }
  const bool ok = std::fwrite(out.data(), 1, out.size(), f) == out.size();
  if (std::fclose(f) != 0 || !ok) throw IoError(path + ": write failed");
}

world::VoxelGrid readGrid(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open");
  std::string line;
  world::GridGeometry g;
  int line_no = 0;
  auto expect = [&](const std::string& kw) {
    if (!std::getline(in, line)) throw ParseError(path, line_no + 1, "truncated header");
    ++line_no;
    if (line.rfind(kw, 0) != 0) throw ParseError(path, line_no, "expected '" + kw + "'");
    return std::istringstream(line.substr(kw.size()));
  };
  expect("ESSGRID 1");
  { auto s = expect("origin"); s >> g.origin.x() >> g.origin.y() >> g.origin.z(); }
  { auto s = expect("resolution"); s >> g.resolution; }
  { auto s = expect("size"); s >> g.size.x() >> g.size.y() >> g.size.z(); }
  expect("encoding rle-u8-u32");
  expect("data");
  if (!(g.resolution > 0) || (g.size.array() <= 0).any()) throw ParseError(path, 4, "bad grid geometry");
  world::VoxelGrid grid(g);
  auto& d = grid.data();
  std::size_t pos = 0;
  char rec[5];
  while (pos < d.size()) {
    if (!in.read(rec, 5)) throw ParseError(path, 0, "grid data shorter than its size");
    std::uint32_t len;
    std::memcpy(&len, rec + 1, 4);
    if (pos + len > d.size()) throw ParseError(path, 0, "grid data longer than its size");
    std::memset(d.data() + pos, static_cast<unsigned char>(rec[0]), len);
    pos += len;
  }
  return grid;
}

std::size_t writeOctomapBt(const std::string& path, const world::VoxelGrid& grid) {
  const auto& g = grid.geometry();
  octomap::OcTree tree(g.resolution);
  std::size_t n = 0;
  const auto& d = grid.data();
  std::size_t idx = 0;
  for (int k = 0; k < g.size.z(); ++k)
    for (int j = 0; j < g.size.y(); ++j)
      for (int i = 0; i < g.size.x(); ++i, ++idx) {
        if (!d[idx]) continue;
        const Eigen::Vector3d c = g.center({i, j, k});
        octomap::OcTreeKey key;
        if (!tree.coordToKeyChecked(octomap::point3d(static_cast<float>(c.x()), static_cast<float>(c.y()),
                                                     static_cast<float>(c.z())), key))
          throw IoError(path + ": voxel outside OctoMap's key range");
        tree.updateNode(key, tree.getClampingThresMaxLog(), true);  // lazy: no inner updates
        ++n;
      }
  tree.updateInnerOccupancy();
  tree.prune();
  if (!tree.writeBinary(path)) throw IoError(path + ": cannot write OctoMap file");
  return n;
}

world::VoxelGrid readOctomapBtIntoGrid(const std::string& path, const world::GridGeometry& g) {
  octomap::OcTree tree(g.resolution);
  if (!tree.readBinary(path)) throw IoError(path + ": cannot read OctoMap file");
  world::VoxelGrid grid(g);
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    // A pruned leaf covers a cube of several voxels: mark each voxel centre inside it.
    const double size = it.getSize(), half = 0.5 * size;
    const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
    const Eigen::Vector3i lo = g.voxelOf(c - Eigen::Vector3d::Constant(half - 0.25 * g.resolution));
    const Eigen::Vector3i hi = g.voxelOf(c + Eigen::Vector3d::Constant(half - 0.25 * g.resolution));
    for (int k = lo.z(); k <= hi.z(); ++k)
      for (int j = lo.y(); j <= hi.y(); ++j)
        for (int i = lo.x(); i <= hi.x(); ++i)
          if (g.contains({i, j, k})) grid.set({i, j, k}, 1);
  }
  return grid;
}

void writeGridMap(const std::string& pgm_path, const std::string& yaml_path, const world::Grid2D& grid) {
  std::FILE* f = std::fopen(pgm_path.c_str(), "wb");
  if (!f) throw IoError(pgm_path + ": cannot write");
  std::fprintf(f, "P5\n# ess 2D projection, resolution %.6g m\n%d %d\n255\n", grid.resolution, grid.width, grid.height);
  std::vector<unsigned char> row(static_cast<std::size_t>(grid.width));
  for (int j = grid.height - 1; j >= 0; --j) {
    for (int i = 0; i < grid.width; ++i) row[i] = grid.at(i, j) ? 0 : 254;
    std::fwrite(row.data(), 1, row.size(), f);
  }
  if (std::fclose(f) != 0) throw IoError(pgm_path + ": write failed");
  std::ofstream y(yaml_path);
  if (!y) throw IoError(yaml_path + ": cannot write");
  const auto slash = pgm_path.find_last_of('/');
  y << "# map_server-style description of " << pgm_path.substr(slash + 1) << "\n"
    << "image: " << pgm_path.substr(slash + 1) << "\n"
    << "resolution: " << grid.resolution << "  # m per cell\n"
    << "origin: [" << grid.origin.x() << ", " << grid.origin.y() << ", 0.0]  # m, lower-left cell corner\n"
    << "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  if (!y) throw IoError(yaml_path + ": write failed");
}

}  // namespace ess::io
