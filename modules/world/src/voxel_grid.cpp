#include "ess/world/voxel_grid.hpp"

#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace ess::world {
namespace {

// Coordinates in voxel units, snapped to the integer when within 1e-7 of it, so that faces lying
// on voxel boundaries (floor at z = 0, walls) are classified exactly despite floating point.
inline double snap(double u) {
  const double r = std::round(u);
  return std::fabs(u - r) < 1e-7 ? r : u;
}

inline Eigen::Vector3d toUnits(const Eigen::Vector3d& p, const GridGeometry& g) {
  const Eigen::Vector3d u = (p - g.origin) / g.resolution;
  return {snap(u.x()), snap(u.y()), snap(u.z())};
}

// Akenine-Moeller triangle/box overlap on a box centred at the origin with half-size h.
bool triBoxCentered(const Eigen::Vector3d& v0, const Eigen::Vector3d& v1, const Eigen::Vector3d& v2,
                    double h) {
  const Eigen::Vector3d e[3] = {v1 - v0, v2 - v1, v0 - v2};
  const Eigen::Vector3d* v[3] = {&v0, &v1, &v2};
  // 9 axes: cross products of box axes and edges.
  for (int i = 0; i < 3; ++i) {
    for (int a = 0; a < 3; ++a) {
      Eigen::Vector3d axis = Eigen::Vector3d::Zero();
      // axis = unit_a x e[i]
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      axis[b] = -e[i][c];
      axis[c] = e[i][b];
      const double p0 = axis.dot(*v[0]), p1 = axis.dot(*v[1]), p2 = axis.dot(*v[2]);
      const double mn = std::min({p0, p1, p2}), mx = std::max({p0, p1, p2});
      const double r = h * (std::fabs(axis[b]) + std::fabs(axis[c]));
      if (mn > r || mx < -r) return false;
    }
  }
  // 3 box face normals.
  for (int a = 0; a < 3; ++a) {
    const double mn = std::min({v0[a], v1[a], v2[a]}), mx = std::max({v0[a], v1[a], v2[a]});
    if (mn > h || mx < -h) return false;
  }
  // Triangle plane.
  const Eigen::Vector3d n = e[0].cross(e[1]);
  const double d = n.dot(v0);
  const double r = h * (std::fabs(n.x()) + std::fabs(n.y()) + std::fabs(n.z()));
  return std::fabs(d) <= r;
}

// The half-open voxel [i, i + 1) in voxel units is tested as the closed box [i - e, i + 1 - e]:
// a face lying exactly on the boundary u = i is then e inside voxel i and e outside voxel i - 1,
// robustly despite rounding (e = 1e-6 voxel, far above the error of coordinates up to 1e6 voxels).
constexpr double kEps = 1e-6;

bool triVoxelUnits(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                   const Eigen::Vector3i& v) {
  const Eigen::Vector3d center = v.cast<double>() + Eigen::Vector3d::Constant(0.5 - kEps);
  return triBoxCentered(a - center, b - center, c - center, 0.5);
}

}  // namespace

GridGeometry GridGeometry::covering(const Aabb& bounds, double resolution) {
  GridGeometry g;
  g.resolution = resolution;
  if (bounds.empty()) return g;
  Eigen::Vector3i lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = static_cast<int>(std::floor(snap(bounds.min[a] / resolution)));
    hi[a] = static_cast<int>(std::floor(snap(bounds.max[a] / resolution)));
  }
  g.origin = lo.cast<double>() * resolution;
  g.size = hi - lo + Eigen::Vector3i::Ones();
  return g;
}

namespace {
std::string humanBytes(double b) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (b >= 1000 && u < 6) {
    b /= 1000;
    ++u;
  }
  char s[32];
  std::snprintf(s, sizeof s, "%.3g %s", b, units[u]);
  return s;
}
}  // namespace

GridGeometry checkedCovering(const Aabb& bounds, double resolution, const std::string& parameter, double bytes_per_voxel) {
  if (bounds.empty()) return GridGeometry::covering(bounds, resolution);
  double n[3], voxels = 1;
  bool too_wide = false;
  for (int a = 0; a < 3; ++a) {
    n[a] = std::floor(bounds.max[a] / resolution) - std::floor(bounds.min[a] / resolution) + 1;
    too_wide = too_wide || !(n[a] < static_cast<double>(INT_MAX));
    voxels *= n[a];
  }
  const double need = voxels * bytes_per_voxel;
  const double have = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGESIZE));
  if (too_wide || !(need <= have)) {
    char b[512];
    std::snprintf(b, sizeof b,
                  "%s = %g m over the world's %.6g x %.6g x %.6g m needs a %.0f x %.0f x %.0f voxel grid (%.3g voxels, %s)",
                  parameter.c_str(), resolution, bounds.max.x() - bounds.min.x(), bounds.max.y() - bounds.min.y(),
                  bounds.max.z() - bounds.min.z(), n[0], n[1], n[2], voxels, humanBytes(need).c_str());
    throw std::invalid_argument(std::string(b) + (too_wide ? ", more voxels per axis than a grid index holds"
                                                           : ", more than this machine's " + humanBytes(have) + " of memory") +
                                ": use a coarser " + parameter + " (or a smaller world)");
  }
  return GridGeometry::covering(bounds, resolution);
}

std::size_t VoxelGrid::countOccupied() const {
  return static_cast<std::size_t>(std::count_if(data_.begin(), data_.end(), [](std::uint8_t v) { return v != 0; }));
}

std::vector<Eigen::Vector3i> VoxelGrid::occupiedVoxels() const {
  std::vector<Eigen::Vector3i> out;
  const auto& s = geom_.size;
  std::size_t idx = 0;
  for (int k = 0; k < s.z(); ++k)
    for (int j = 0; j < s.y(); ++j)
      for (int i = 0; i < s.x(); ++i, ++idx)
        if (data_[idx]) out.emplace_back(i, j, k);
  return out;
}

bool triangleOverlapsVoxel(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           const Eigen::Vector3d& c, const Eigen::Vector3d& box_min, double res) {
  GridGeometry g;
  g.origin = box_min;
  g.resolution = res;
  return triVoxelUnits(toUnits(a, g), toUnits(b, g), toUnits(c, g), Eigen::Vector3i::Zero());
}

namespace {

// Calls set(a, b, c, v, single) for every voxel v of the grid in the bounding box of each face
// (a, b, c in voxel units; the box's low corner floor(min + lo_shift), single when the box is one
// voxel); set returns whether it set the voxel. Returns how many it set.
template <class Set>
std::size_t forEachFaceBox(const Mesh& mesh, const GridGeometry& g, double lo_shift, Set set) {
  std::size_t newly = 0;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d a = toUnits(mesh.vertices[f[0]], g);
    const Eigen::Vector3d b = toUnits(mesh.vertices[f[1]], g);
    const Eigen::Vector3d c = toUnits(mesh.vertices[f[2]], g);
    Eigen::Vector3i lo, hi;
    for (int ax = 0; ax < 3; ++ax) {
      lo[ax] = std::max(0, static_cast<int>(std::floor(std::min({a[ax], b[ax], c[ax]}) + lo_shift)));
      hi[ax] = std::min(g.size[ax] - 1, static_cast<int>(std::floor(std::max({a[ax], b[ax], c[ax]}) + kEps)));
    }
    if ((lo.array() > hi.array()).any()) continue;
    const bool single = (lo == hi);
    for (int k = lo.z(); k <= hi.z(); ++k)
      for (int j = lo.y(); j <= hi.y(); ++j)
        for (int i = lo.x(); i <= hi.x(); ++i) newly += set(a, b, c, Eigen::Vector3i(i, j, k), single) ? 1 : 0;
  }
  return newly;
}

}  // namespace

std::size_t voxelizeSurface(const Mesh& mesh, VoxelGrid& grid, std::uint8_t value) {
  const GridGeometry& g = grid.geometry();
  auto& data = grid.data();
  return forEachFaceBox(mesh, g, kEps, [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                          const Eigen::Vector3i& v, bool single) {
    std::uint8_t& d = data[g.index(v)];
    if (d == value || !(single || triVoxelUnits(a, b, c, v))) return false;
    d = value;
    return true;
  });
}

std::size_t markBoundaryTouches(const Mesh& mesh, VoxelGrid& grid, std::uint8_t value) {
  const GridGeometry& g = grid.geometry();
  auto& data = grid.data();
  return forEachFaceBox(mesh, g, -kEps, [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                           const Eigen::Vector3i& v, bool) {
    std::uint8_t& d = data[g.index(v)];
    if (d != 0) return false;
    // The closed voxel [i - e, i + 1 + e] overlaps a face on its boundary; the half-open one not.
    const Eigen::Vector3d center = v.cast<double>() + Eigen::Vector3d::Constant(0.5);
    if (!triBoxCentered(a - center, b - center, c - center, 0.5 + kEps) || triVoxelUnits(a, b, c, v)) return false;
    d = value;
    return true;
  });
}

}  // namespace ess::world
