#include "ess/world/sampling.hpp"

#include <cmath>

namespace ess::world {

void sampleSurface(const Mesh& mesh, double density_per_m2, std::int32_t label, std::mt19937_64& rng,
                   LabeledCloud& out) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& idx = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices[idx[0]];
    const Eigen::Vector3d e1 = mesh.vertices[idx[1]] - a;
    const Eigen::Vector3d e2 = mesh.vertices[idx[2]] - a;
    const double expected = 0.5 * e1.cross(e2).norm() * density_per_m2;
    auto n = static_cast<std::size_t>(std::floor(expected));
    if (u01(rng) < expected - static_cast<double>(n)) ++n;
    for (std::size_t k = 0; k < n; ++k) {
      double r1 = u01(rng), r2 = u01(rng);
      if (r1 + r2 > 1.0) {  // fold the square onto the triangle: uniform barycentric
        r1 = 1.0 - r1;
        r2 = 1.0 - r2;
      }
      out.points.push_back((a + r1 * e1 + r2 * e2).cast<float>());
      out.labels.push_back(label);
    }
  }
}

}  // namespace ess::world
