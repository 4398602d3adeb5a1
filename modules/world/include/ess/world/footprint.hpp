#pragma once
// 2D footprints of objects for overlap checks (layout validation, disturbance).

#include "ess/world/mesh.hpp"

#include <Eigen/Core>
#include <vector>

namespace ess::world {

/// Convex polygon, counter-clockwise, in the x-y plane.
using Polygon2 = std::vector<Eigen::Vector2d>;

/// Convex hull of the mesh's vertices projected on x-y (Andrew's monotone chain).
Polygon2 footprintOf(const Mesh& mesh);
/// The footprint moved by a planar pose (x, y, yaw).
Polygon2 transformFootprint(const Polygon2& poly, double x, double y, double yaw);
/// True when two convex polygons overlap by more than `tolerance_m` (separating axis theorem).
bool convexOverlap(const Polygon2& a, const Polygon2& b, double tolerance_m = 1e-6);
/// True when `p` lies inside the convex polygon or on its boundary.
bool insideConvex(const Polygon2& poly, const Eigen::Vector2d& p);
/// Axis-aligned bounds of a polygon: (min, max).
std::pair<Eigen::Vector2d, Eigen::Vector2d> polygonBounds(const Polygon2& poly);

}  // namespace ess::world
