#include "ess/world/primitives.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::world::prim {
namespace {

// Adds a quad (a, b, c, d counter-clockwise from outside) as two triangles.
void addQuad(Mesh& m, int a, int b, int c, int d) {
  m.faces.emplace_back(a, b, c);
  m.faces.emplace_back(a, c, d);
}

double signedArea(const std::vector<Eigen::Vector2d>& p) {
  double a = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& u = p[i];
    const auto& v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * a;
}

double cross2(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Generic extrusion of a 2D outline along an axis; `lift` maps (u, v, w) to 3D.
template <typename Lift>
Mesh extrude(std::vector<Eigen::Vector2d> outline, double w0, double w1, Lift lift, bool flip) {
  if (outline.size() < 3) throw std::invalid_argument("prism outline needs 3 or more points");
  if (signedArea(outline) < 0) std::reverse(outline.begin(), outline.end());
  const int n = static_cast<int>(outline.size());
  Mesh m;
  for (const auto& p : outline) m.vertices.push_back(lift(p.x(), p.y(), w0));
  for (const auto& p : outline) m.vertices.push_back(lift(p.x(), p.y(), w1));
  const auto tris = triangulatePolygon(outline);
  for (const auto& t : tris) {
    // bottom faces away from +w, top faces +w
    if (!flip) {
      m.faces.emplace_back(t[0], t[2], t[1]);
      m.faces.emplace_back(n + t[0], n + t[1], n + t[2]);
    } else {
      m.faces.emplace_back(t[0], t[1], t[2]);
      m.faces.emplace_back(n + t[0], n + t[2], n + t[1]);
    }
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    if (!flip)
      addQuad(m, i, j, n + j, n + i);
    else
      addQuad(m, j, i, n + i, n + j);
  }
  return m;
}

}  // namespace

std::vector<Eigen::Vector3i> triangulatePolygon(const std::vector<Eigen::Vector2d>& outline) {
  std::vector<Eigen::Vector3i> tris;
  const int n = static_cast<int>(outline.size());
  if (n < 3) return tris;
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;
  if (signedArea(outline) < 0) std::reverse(idx.begin(), idx.end());
  int guard = 0;
  while (idx.size() > 3 && guard++ < 10 * n) {
    bool clipped = false;
    const int m = static_cast<int>(idx.size());
    for (int i = 0; i < m; ++i) {
      const int a = idx[(i + m - 1) % m], b = idx[i], c = idx[(i + 1) % m];
      if (cross2(outline[a], outline[b], outline[c]) <= 1e-15) continue;  // reflex or flat
      bool contains = false;
      for (int k : idx) {
        if (k == a || k == b || k == c) continue;
        const auto& p = outline[k];
        if (cross2(outline[a], outline[b], p) >= 0 && cross2(outline[b], outline[c], p) >= 0 &&
            cross2(outline[c], outline[a], p) >= 0) {
          contains = true;
          break;
        }
      }
      if (contains) continue;
      tris.emplace_back(a, b, c);
      idx.erase(idx.begin() + i);
      clipped = true;
      break;
    }
    if (!clipped) break;  // degenerate outline: fall back to a fan below
  }
  if (idx.size() == 3) {
    tris.emplace_back(idx[0], idx[1], idx[2]);
  } else {
    for (std::size_t i = 1; i + 1 < idx.size(); ++i) tris.emplace_back(idx[0], idx[i], idx[i + 1]);
  }
  return tris;
}

Mesh boxMinMax(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Mesh m;
  for (int k = 0; k < 8; ++k)
    m.vertices.emplace_back((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(),
                            (k & 4) ? hi.z() : lo.z());
  // vertex index = x + 2y + 4z
  addQuad(m, 0, 2, 3, 1);  // z-
  addQuad(m, 4, 5, 7, 6);  // z+
  addQuad(m, 0, 1, 5, 4);  // y-
  addQuad(m, 2, 6, 7, 3);  // y+
  addQuad(m, 0, 4, 6, 2);  // x-
  addQuad(m, 1, 3, 7, 5);  // x+
  return m;
}

Mesh box(const Eigen::Vector3d& size, const Eigen::Vector3d& center) {
  return boxMinMax(center - 0.5 * size, center + 0.5 * size);
}

Mesh box(const Eigen::Vector3d& size, const Eigen::Isometry3d& pose) {
  return boxMinMax(-0.5 * size, 0.5 * size).transformed(pose);
}

Mesh frustumZ(double r0, double r1, double z0, double z1, double cx, double cy, int segments) {
  if (segments < 3) throw std::invalid_argument("frustum needs 3 or more segments");
  if (z1 < z0) {
    std::swap(z0, z1);
    std::swap(r0, r1);
  }
  Mesh m;
  const int n = segments;
  for (int ring = 0; ring < 2; ++ring) {
    const double r = ring ? r1 : r0, z = ring ? z1 : z0;
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * M_PI * i / n;
      m.vertices.emplace_back(cx + r * std::cos(a), cy + r * std::sin(a), z);
    }
  }
  const int c0 = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(cx, cy, z0);
  m.vertices.emplace_back(cx, cy, z1);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    if (r0 > 0) m.faces.emplace_back(c0, j, i);
    if (r1 > 0) m.faces.emplace_back(c0 + 1, n + i, n + j);
    if (r0 > 0 && r1 > 0) {
      addQuad(m, i, j, n + j, n + i);
    } else if (r0 > 0) {
      m.faces.emplace_back(i, j, c0 + 1);
    } else {
      m.faces.emplace_back(c0, n + j, n + i);
    }
  }
  cleanMesh(m);
  return m;
}

Mesh cylinderZ(double radius, double z0, double z1, double cx, double cy, int segments) {
  return frustumZ(radius, radius, z0, z1, cx, cy, segments);
}

Mesh cylinderBetween(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius,
                     int segments) {
  const Eigen::Vector3d d = p1 - p0;
  const double len = d.norm();
  if (!(len > 0)) throw std::invalid_argument("cylinderBetween: coincident end points");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len)
                      .toRotationMatrix();
  pose.translation() = p0;
  return cylinderZ(radius, 0.0, len, 0, 0, segments).transformed(pose);
}

Mesh prismZ(const std::vector<Eigen::Vector2d>& outline, double z0, double z1) {
  if (z1 < z0) std::swap(z0, z1);
  return extrude(
      outline, z0, z1, [](double u, double v, double w) { return Eigen::Vector3d(u, v, w); },
      false);
}

Mesh prismY(const std::vector<Eigen::Vector2d>& outline_xz, double y0, double y1) {
  if (y1 < y0) std::swap(y0, y1);
  // (u, v, w) = (x, z, y): this frame is left-handed relative to (x, y, z), so faces are flipped.
  return extrude(
      outline_xz, y0, y1, [](double u, double v, double w) { return Eigen::Vector3d(u, w, v); },
      true);
}

}  // namespace ess::world::prim
