#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// Ray casting on the default factory at 0.1 m: the dense DDA (DenseRayCaster) against OctoMap's
/// castRay (OctomapRayCaster) on the same rays (1-degree spheres from 20 free points at z = 1 m,
/// OS0-128 scans of 2048 x 128 beams from 5 of them; 60 m, unknown passed through). Keys
/// raycast.*: rays/s of both, their ratio, the fraction of rays with the same outcome and voxel;
/// the dense caster's castMany one ray at a time (no SIMD lanes) in the same run as a baseline
/// (ratio_one_ray_at_a_time, lanes_speedup, lanes_hits_identical).
Json benchRaycast(const std::string& source_dir);
}  // namespace ess::bench
