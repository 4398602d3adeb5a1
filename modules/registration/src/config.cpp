#include "ess/registration/config.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::registration {

void declare(params::Schema& s, RegistrationConfig& c) {
  using params::between;
  using params::fraction;
  using params::nonNegative;
  using params::positive;
  s.section("registration",
            "Terrestrial scan registration (issue #13; docs/registration.md): pairwise ICP of overlapping scans, a pose "
            "graph, the block anchored to the prior's hall shell.");
  s.numbers("voxel_levels_m", c.voxel_levels_m, "m", positive(), "voxel edges of the coarse-to-fine pyramid, coarse first");
  s.number("max_range_m", c.max_range_m, "m", positive(), "points farther from their scanner are not used");
  s.number("min_range_m", c.min_range_m, "m", nonNegative(), "points nearer to their scanner are not used");
  s.integer("max_source_points", c.max_source_points, "count", 100, 100000000,
            "points per level a scan brings as the moving side of a link (a fixed random subset)");
  s.integer("normal_neighbours", c.normal_neighbours, "count", 4, 100, "neighbours of a point's normal (PCA)");
  s.number("max_planarity", c.max_planarity, "unitless", fraction(),
           "a point whose smallest / middle PCA eigenvalue exceeds this (an edge, a corner) has no normal and pairs with "
           "nothing");
  s.count("seed", c.seed, "integer", "seed of the subsampling");
  s.number("overlap_voxel_m", c.overlap_voxel_m, "m", positive(), "cell of the overlap test on the estimated poses");
  s.number("min_overlap", c.min_overlap, "unitless", fraction(),
           "shared cells / the smaller scan's cells needed to try a link");
  s.integer("max_links_per_scan", c.max_links_per_scan, "count", 1, 1000, "the best-overlapping partners a scan is linked to");
  s.integer("icp_max_iterations", c.icp_max_iterations, "count", 1, 10000, "Gauss-Newton iterations per pyramid level");
  s.integer("steps_per_pairing", c.steps_per_pairing, "count", 1, 100,
            "Gauss-Newton steps on the same pairs before pairing again (levels after the coarsest; pairing is the "
            "costly part)");
  s.number("correspondence_factor", c.correspondence_factor, "unitless", positive(),
           "pairing distance of a level = this * its voxel edge");
  s.number("first_correspondence_m", c.first_correspondence_m, "m", positive(),
           "pairing distance of the coarsest level, at least (covers the estimated poses' errors)");
  s.number("icp_convergence_m", c.icp_convergence_m, "m", positive(),
           "an update moving a point 10 m away less than this ends a level");
  s.integer("min_correspondences", c.min_correspondences, "count", 6, 100000000, "fewer paired points: the link failed");
  s.number("inlier_distance_m", c.inlier_distance_m, "m", positive(),
           "|point-to-plane residual| of an inlier at the finest level");
  s.number("max_residual_rms_m", c.max_residual_rms_m, "m", positive(), "inlier RMS above this: the link failed");
  s.number("weak_residual_rms_m", c.weak_residual_rms_m, "m", positive(), "inlier RMS above this: the link is weak");
  s.number("min_inlier_fraction", c.min_inlier_fraction, "unitless", fraction(), "inliers / paired points below this: failed");
  s.number("weak_inlier_fraction", c.weak_inlier_fraction, "unitless", fraction(), "below this: weak");
  s.number("weak_overlap", c.weak_overlap, "unitless", fraction(), "overlap below this: weak");
  s.number("degenerate_min_eigenvalue", c.degenerate_min_eigenvalue, "unitless", nonNegative(),
           "smallest eigenvalue of the link's information per paired point (rotations scaled by the points' RMS "
           "radius) below this: degenerate (a corridor that does not constrain its axis); a degenerate link is "
           "reported and left out of the graph");
  s.number("max_correction_m", c.max_correction_m, "m", positive(), "a link moving its relative pose more: failed");
  s.scaled("max_correction_deg", c.max_correction_rad, M_PI / 180, "deg", positive(), "a link turning its relative pose more: failed");
  s.integer("graph_max_iterations", c.graph_max_iterations, "count", 1, 10000, "Levenberg-Marquardt iterations of the pose graph");
  s.number("consistency_m", c.consistency_m, "m", positive(),
           "a link the optimised graph disagrees with by more than this fails and the graph is optimised again");
  s.scaled("consistency_deg", c.consistency_rad, M_PI / 180, "deg", positive(), "the same for the angle");
  s.number("shell_density_per_m2", c.shell_density_per_m2, "1/m^2", positive(),
           "samples (with face normals) of the prior's hall shell: floor, walls, roof, pillars; never the objects");
  s.numbers("anchor_correspondence_m", c.anchor_correspondence_m, "m", positive(),
            "pairing distances of the anchoring, one stage each, large to small");
  s.integer("anchor_level", c.anchor_level, "index", 0, 16, "pyramid level whose points anchor the block");
  s.integer("anchor_max_points", c.anchor_max_points, "count", 100, 100000000, "points of the block used to anchor it");
  s.number("anchor_normal_deg", c.anchor_normal_deg, "deg", between(0, 90),
           "a point pairs with a shell sample only when their normals agree within this (an object's side next to the "
           "floor does not pair with the floor)");
  s.boolean("per_scan_shell", c.per_scan_shell,
            "after the block's anchoring, each scan's own fit on the shell (its information: only the directions the "
            "shell it sees constrains) joins the pose graph as a factor, and the graph is optimised once more");
  s.integer("anchor_min_inliers", c.anchor_min_inliers, "count", 6, 100000000,
            "fewer shell inliers: the block is not anchored and its scans fail");
  s.integer("num_threads", c.num_threads, "count", 1, 256, "worker threads");
  s.check([&c] {
    for (std::size_t i = 1; i < c.voxel_levels_m.size(); ++i)
      if (c.voxel_levels_m[i] > c.voxel_levels_m[i - 1])
        throw std::invalid_argument("voxel_levels_m must be coarse first (non-increasing)");
    if (c.voxel_levels_m.empty()) throw std::invalid_argument("voxel_levels_m must not be empty");
    if (c.anchor_correspondence_m.empty()) throw std::invalid_argument("anchor_correspondence_m must not be empty");
    if (c.anchor_level >= static_cast<int>(c.voxel_levels_m.size()))
      throw std::invalid_argument("anchor_level must index voxel_levels_m");
    if (c.min_range_m >= c.max_range_m) throw std::invalid_argument("min_range_m must be < max_range_m");
    if (c.weak_residual_rms_m > c.max_residual_rms_m)
      throw std::invalid_argument("weak_residual_rms_m must be <= max_residual_rms_m");
    if (c.min_inlier_fraction > c.weak_inlier_fraction)
      throw std::invalid_argument("min_inlier_fraction must be <= weak_inlier_fraction");
  });
}

void RegistrationConfig::checkValid() const {
  RegistrationConfig copy = *this;
  params::Schema s;
  declare(s, copy);
  s.validate();
}

}  // namespace ess::registration
