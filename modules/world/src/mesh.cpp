#include "ess/world/mesh.hpp"

#include <cmath>

namespace ess::world {

void Mesh::append(const Mesh& other) {
  const int offset = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  faces.reserve(faces.size() + other.faces.size());
  for (const auto& f : other.faces) faces.emplace_back(f.array() + offset);
}

Mesh Mesh::transformed(const Eigen::Isometry3d& pose) const {
  Mesh out;
  out.faces = faces;
  out.vertices.reserve(vertices.size());
  for (const auto& v : vertices) out.vertices.push_back(pose * v);
  return out;
}

void Mesh::translate(const Eigen::Vector3d& t) {
  for (auto& v : vertices) v += t;
}

Aabb Mesh::bounds() const {
  Aabb b;
  for (const auto& f : faces)
    for (int k = 0; k < 3; ++k) b.extend(vertices[f[k]]);
  return b;
}

double Mesh::faceArea(std::size_t i) const {
  const auto& f = faces[i];
  return 0.5 * (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]).norm();
}

double Mesh::area() const {
  double a = 0;
  for (std::size_t i = 0; i < faces.size(); ++i) a += faceArea(i);
  return a;
}

Eigen::Vector3d Mesh::surfaceCentroid() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double total = 0;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto& f = faces[i];
    const double a = faceArea(i);
    c += a * (vertices[f[0]] + vertices[f[1]] + vertices[f[2]]) / 3.0;
    total += a;
  }
  return total > 0 ? Eigen::Vector3d(c / total) : c;
}

MeshCleanReport cleanMesh(Mesh& mesh, double min_area_m2) {
  MeshCleanReport r;
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) ++r.non_finite_vertices;
  const int n = static_cast<int>(mesh.vertices.size());
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) {
    if ((f.array() < 0).any() || (f.array() >= n).any()) {
      ++r.out_of_range_faces;
      continue;
    }
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) {
      ++r.degenerate_faces_dropped;
      continue;
    }
    const auto& a = mesh.vertices[f[0]];
    const double area = 0.5 * (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a).norm();
    if (!(area > min_area_m2)) {  // also drops NaN areas
      ++r.degenerate_faces_dropped;
      continue;
    }
    kept.push_back(f);
  }
  mesh.faces.swap(kept);
  return r;
}

Eigen::Vector3d normalizeTemplate(Mesh& mesh) {
  if (mesh.empty()) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d c = mesh.surfaceCentroid();
  const Aabb b = mesh.bounds();
  const Eigen::Vector3d t(-c.x(), -c.y(), -b.min.z());
  mesh.translate(t);
  return t;
}

Eigen::Isometry3d poseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  p.translation() = xyz;
  return p;
}

}  // namespace ess::world
