#include "ess/world/footprint.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ess::world {

Polygon2 footprintOf(const Mesh& mesh) {
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) pts.emplace_back(v.x(), v.y());
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) return pts;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  Polygon2 hull(2 * pts.size());
  std::size_t k = 0;
  for (const auto& p : pts) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  hull.resize(k - 1);
  return hull;
}

Polygon2 transformFootprint(const Polygon2& poly, double x, double y, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Polygon2 out;
  out.reserve(poly.size());
  for (const auto& p : poly) out.emplace_back(x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y());
  return out;
}

namespace {
// Penetration depth of a and b along the normals of a's edges; negative means separated.
double minOverlapAlongEdges(const Polygon2& a, const Polygon2& b) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector2d e = a[(i + 1) % a.size()] - a[i];
    const double len = e.norm();
    if (len <= 0) continue;
    const Eigen::Vector2d n(e.y() / len, -e.x() / len);
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (const auto& p : a) {
      amin = std::min(amin, n.dot(p));
      amax = std::max(amax, n.dot(p));
    }
    for (const auto& p : b) {
      bmin = std::min(bmin, n.dot(p));
      bmax = std::max(bmax, n.dot(p));
    }
    best = std::min(best, std::min(amax, bmax) - std::max(amin, bmin));
  }
  return best;
}
}  // namespace

bool convexOverlap(const Polygon2& a, const Polygon2& b, double tolerance_m) {
  if (a.size() < 3 || b.size() < 3) return false;
  return std::min(minOverlapAlongEdges(a, b), minOverlapAlongEdges(b, a)) > tolerance_m;
}

bool insideConvex(const Polygon2& poly, const Eigen::Vector2d& p) {
  if (poly.size() < 3) return false;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d e = poly[(i + 1) % poly.size()] - poly[i], d = p - poly[i];
    if (e.x() * d.y() - e.y() * d.x() < 0) return false;  // right of a counter-clockwise edge
  }
  return true;
}

std::pair<Eigen::Vector2d, Eigen::Vector2d> polygonBounds(const Polygon2& poly) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = Eigen::Vector2d::Constant(-1e300);
  for (const auto& p : poly) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

}  // namespace ess::world
