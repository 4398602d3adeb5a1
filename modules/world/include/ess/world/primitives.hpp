#pragma once
// Closed triangle-mesh primitives for building procedural templates. All outward-facing.

#include "ess/world/mesh.hpp"

namespace ess::world::prim {

/// Axis-aligned box from its two corners.
Mesh boxMinMax(const Eigen::Vector3d& min, const Eigen::Vector3d& max);
/// Axis-aligned box of `size` centred at `center`.
Mesh box(const Eigen::Vector3d& size, const Eigen::Vector3d& center);
/// Box of `size` centred at the origin of `pose` (any orientation).
Mesh box(const Eigen::Vector3d& size, const Eigen::Isometry3d& pose);

/// Vertical cylinder (axis +z) of `radius`, from z0 to z1, centred at (cx, cy), `segments` sides.
Mesh cylinderZ(double radius, double z0, double z1, double cx = 0, double cy = 0, int segments = 24);
/// Cylinder between two points (any direction).
Mesh cylinderBetween(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius,
                     int segments = 16);
/// Truncated cone along +z: radius r0 at z0, r1 at z1 (r1 may be 0 for a cone).
Mesh frustumZ(double r0, double r1, double z0, double z1, double cx = 0, double cy = 0,
              int segments = 24);
/// Prism: the simple polygon `outline` (x-y, counter-clockwise, convex or not) extruded from z0 to
/// z1.
Mesh prismZ(const std::vector<Eigen::Vector2d>& outline, double z0, double z1);
/// Prism whose polygon lies in the x-z plane, extruded along y from y0 to y1 (e.g. a ramp or a
/// triangular profile seen from the side).
Mesh prismY(const std::vector<Eigen::Vector2d>& outline_xz, double y0, double y1);

/// Triangulates a simple polygon (ear clipping). Returns index triples into `outline`.
std::vector<Eigen::Vector3i> triangulatePolygon(const std::vector<Eigen::Vector2d>& outline);

}  // namespace ess::world::prim
