#pragma once
// Uniform surface sampling: the reference point cloud of App. A.3 (1 point / cm^2 by default).

#include "ess/world/mesh.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

namespace ess::world {

/// Points with a per-point label (the object id; -1 for the hall shell).
struct LabeledCloud {
  std::vector<Eigen::Vector3f> points;  ///< m
  std::vector<std::int32_t> labels;
  std::size_t size() const { return points.size(); }
};

/// Samples `mesh`'s surface uniformly at `density_per_m2` points per m^2 (10 000 = 1 / cm^2):
/// each face gets floor(area * density) points plus one more with the fractional probability, at
/// uniform barycentric positions. Appends to `out` with `label`. Deterministic for a given `rng`.
void sampleSurface(const Mesh& mesh, double density_per_m2, std::int32_t label, std::mt19937_64& rng,
                   LabeledCloud& out);

}  // namespace ess::world
