#pragma once
// Dense voxel grids aligned to multiples of the resolution (so voxels coincide with OctoMap's).

#include "ess/world/mesh.hpp"

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::world {

/// Geometry of a dense grid. Voxel (i, j, k) covers the half-open box
/// [origin + (i, j, k) * res, origin + (i + 1, j + 1, k + 1) * res).
struct GridGeometry {
  Eigen::Vector3d origin{Eigen::Vector3d::Zero()};  ///< m, a multiple of `resolution`
  double resolution = 0.1;                          ///< voxel edge, m
  Eigen::Vector3i size{Eigen::Vector3i::Zero()};    ///< voxels per axis

  /// The smallest aligned grid holding `bounds` under the half-open convention.
  static GridGeometry covering(const Aabb& bounds, double resolution);
  std::size_t numVoxels() const {
    return static_cast<std::size_t>(size.x()) * size.y() * size.z();
  }
  bool contains(const Eigen::Vector3i& v) const {
    return (v.array() >= 0).all() && (v.array() < size.array()).all();
  }
  std::size_t index(const Eigen::Vector3i& v) const {
    return (static_cast<std::size_t>(v.z()) * size.y() + v.y()) * size.x() + v.x();
  }
  Eigen::Vector3i voxelOf(const Eigen::Vector3d& p) const {
    return ((p - origin) / resolution).array().floor().cast<int>();
  }
  Eigen::Vector3d center(const Eigen::Vector3i& v) const {
    return origin + (v.cast<double>().array() + 0.5).matrix() * resolution;
  }
  Eigen::Vector3d voxelMin(const Eigen::Vector3i& v) const {
    return origin + v.cast<double>() * resolution;
  }
};

/// GridGeometry::covering for a grid built from user parameters: checks first that the grid fits
/// (per-axis sizes that an int holds, `bytes_per_voxel` x voxels within this machine's physical
/// memory) and otherwise throws std::invalid_argument naming `parameter` (e.g. "[pk] resolution_m"),
/// the bounds and the size the grid would need, instead of failing later with std::bad_alloc.
GridGeometry checkedCovering(const Aabb& bounds, double resolution, const std::string& parameter,
                             double bytes_per_voxel = 1.0);

/// A dense occupancy grid: 0 = free/empty, 1 = occupied (surface voxels).
class VoxelGrid {
 public:
  explicit VoxelGrid(const GridGeometry& g) : geom_(g), data_(g.numVoxels(), 0) {}
  VoxelGrid(const VoxelGrid&) = delete;  // 17 M voxels: move, do not copy by accident
  VoxelGrid& operator=(const VoxelGrid&) = delete;
  VoxelGrid(VoxelGrid&&) = default;
  VoxelGrid& operator=(VoxelGrid&&) = default;

  const GridGeometry& geometry() const { return geom_; }
  std::uint8_t at(const Eigen::Vector3i& v) const { return data_[geom_.index(v)]; }
  void set(const Eigen::Vector3i& v, std::uint8_t value) { data_[geom_.index(v)] = value; }
  bool occupied(const Eigen::Vector3i& v) const { return geom_.contains(v) && at(v) != 0; }
  const std::vector<std::uint8_t>& data() const { return data_; }
  std::vector<std::uint8_t>& data() { return data_; }
  std::size_t countOccupied() const;
  /// Every occupied voxel, in index order.
  std::vector<Eigen::Vector3i> occupiedVoxels() const;

 private:
  GridGeometry geom_;
  std::vector<std::uint8_t> data_;
};

/// Exact triangle/voxel overlap test (separating axes, Akenine-Moeller) against the half-open
/// voxel: a face lying exactly on a voxel boundary belongs to the voxel above it only.
bool triangleOverlapsVoxel(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           const Eigen::Vector3d& c, const Eigen::Vector3d& box_min, double res);

/// Marks (sets to `value`) every voxel a face of `mesh` overlaps. Faces outside the grid are
/// clipped. Returns the number of voxels newly set.
std::size_t voxelizeSurface(const Mesh& mesh, VoxelGrid& grid, std::uint8_t value = 1);

/// Marks (sets to `value`) every voxel that a face of `mesh` touches only on the voxel's boundary
/// (it overlaps the closed voxel but not the half-open one) and that is still 0: the voxel below a
/// face lying on a voxel boundary (a hall wall at x = 7.5 m on a 0.1 m grid), or beside an edge on
/// one. A scanner's return from such a face lands on either side of the boundary by rounding and
/// range noise alone, so a scoring truth leaves these voxels out (neither occupied nor free).
/// Call after voxelizeSurface(). Returns the number of voxels set.
std::size_t markBoundaryTouches(const Mesh& mesh, VoxelGrid& grid, std::uint8_t value);

}  // namespace ess::world
