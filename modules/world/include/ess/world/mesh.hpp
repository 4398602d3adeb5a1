#pragma once
// Triangle meshes: the world's geometry of record (templates, placed objects, the hall shell).

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::world {

/// Axis-aligned bounding box in metres. Empty when min > max on any axis.
struct Aabb {
  Eigen::Vector3d min{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity())};
  Eigen::Vector3d max{Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};

  bool empty() const { return (min.array() > max.array()).any(); }
  void extend(const Eigen::Vector3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Aabb& b) {
    if (b.empty()) return;
    extend(b.min);
    extend(b.max);
  }
  Eigen::Vector3d size() const { return empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(max - min); }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
};

/// An indexed triangle mesh; faces index into `vertices`, counter-clockwise seen from outside.
struct Mesh {
  std::vector<Eigen::Vector3d> vertices;  ///< metres
  std::vector<Eigen::Vector3i> faces;     ///< vertex indices

  std::size_t numTriangles() const { return faces.size(); }
  bool empty() const { return faces.empty(); }

  /// Appends `other`, re-indexing its faces.
  void append(const Mesh& other);
  /// Returns a copy with every vertex mapped through `pose`.
  Mesh transformed(const Eigen::Isometry3d& pose) const;
  /// In-place translation.
  void translate(const Eigen::Vector3d& t);
  Aabb bounds() const;
  /// Total surface area, m^2.
  double area() const;
  /// Area of one face, m^2.
  double faceArea(std::size_t f) const;
  /// Area-weighted centroid of the surface.
  Eigen::Vector3d surfaceCentroid() const;
};

/// Outcome of cleaning a mesh read from a file.
struct MeshCleanReport {
  std::size_t degenerate_faces_dropped = 0;  ///< zero-area or repeated-index faces removed
  std::size_t out_of_range_faces = 0;        ///< faces indexing a missing vertex (an error)
  std::size_t non_finite_vertices = 0;       ///< NaN/Inf vertices (an error)
};

/// Drops degenerate faces (area below `min_area_m2` or repeated indices) and counts the problems
/// that make a mesh unusable. Never throws; the caller decides what is fatal.
MeshCleanReport cleanMesh(Mesh& mesh, double min_area_m2 = 1e-12);

/// Moves a template so that its surface's x-y centroid is at (0, 0) and its lowest point at
/// z = 0 (the convention of the thesis, App. A.3). Returns the translation applied.
Eigen::Vector3d normalizeTemplate(Mesh& mesh);

/// Pose of a layout row: translation (x, y, z) and fixed-axis rotations RX, RY, RZ in radians,
/// applied as R = Rz * Ry * Rx.
Eigen::Isometry3d poseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);

}  // namespace ess::world
