#pragma once
// Parameters of the scan registration, one struct, defaults in-class, SI units in the names.
// declare() gives each field's key, unit, range and meaning once ([registration] of
// params/register.ini and --print-params come from it); the INI is read at the edge, never here.

#include "ess/common/params.hpp"

#include <cstdint>
#include <vector>

namespace ess::registration {

struct RegistrationConfig {
  // --- scan preparation ------------------------------------------------------------------
  /// Voxel edges of the coarse-to-fine pyramid, coarse first (default 0.2 0.05 0.02).
  std::vector<double> voxel_levels_m = {0.2, 0.05, 0.02};
  double max_range_m = 30.0;       ///< points farther from their scanner are not used (default 30)
  double min_range_m = 0.3;        ///< nor nearer ones (the robot itself) (default 0.3)
  int max_source_points = 15000;   ///< points per level a scan brings as the moving side of a link (default 15000)
  int normal_neighbours = 10;      ///< neighbours of a point's normal (PCA) (default 10)
  double max_planarity = 0.2;      ///< a point whose smallest / middle PCA eigenvalue exceeds this has no normal (default 0.2)
  std::uint64_t seed = 1;          ///< subsampling (default 1)

  // --- overlap and links ------------------------------------------------------------------
  double overlap_voxel_m = 0.5;    ///< cell of the overlap test on the estimated poses (default 0.5)
  double min_overlap = 0.10;       ///< shared cells / the smaller scan's cells to try a link (default 0.10)
  int max_links_per_scan = 6;      ///< the best-overlapping partners a scan is linked to (default 6)

  // --- pairwise ICP (robust point-to-plane, Gauss-Newton) ---------------------------------
  int icp_max_iterations = 30;            ///< per level (default 30)
  int steps_per_pairing = 3;              ///< Gauss-Newton steps on the same pairs, levels after the coarsest (default 3)
  double correspondence_factor = 4.0;     ///< pairing distance of a level = factor * its voxel (default 4)
  double first_correspondence_m = 1.0;    ///< pairing distance of the coarsest level, at least (default 1.0)
  double icp_convergence_m = 1e-5;        ///< an update moving a point at 10 m less than this ends a level (default 1e-5)
  int min_correspondences = 200;          ///< fewer paired points: the link failed (default 200)
  double inlier_distance_m = 0.01;        ///< |point-to-plane residual| of an inlier at the finest level (default 0.01)
  double max_residual_rms_m = 0.01;       ///< inlier RMS above: failed (default 0.01)
  double weak_residual_rms_m = 0.004;     ///< inlier RMS above: weak (default 0.004)
  double min_inlier_fraction = 0.3;       ///< inliers / paired points below: failed (default 0.3)
  double weak_inlier_fraction = 0.6;      ///< below: weak (default 0.6)
  double weak_overlap = 0.25;             ///< overlap below: weak (default 0.25)
  double degenerate_min_eigenvalue = 0.01;  ///< smallest eigenvalue of the normalised information below: degenerate (default 0.01)
  double max_correction_m = 0.5;          ///< a link moving its relative pose more: failed (default 0.5)
  double max_correction_rad = 0.0872664626; ///< or turning it more (default 5 deg)

  // --- pose graph -------------------------------------------------------------------------
  int graph_max_iterations = 50;          ///< Levenberg-Marquardt iterations (default 50)
  double consistency_m = 0.01;            ///< a link the optimised graph disagrees with by more: failed, graph redone (default 0.01)
  double consistency_rad = 0.0017453293;  ///< or by more than this angle (default 0.1 deg)

  // --- anchoring on the hall shell --------------------------------------------------------
  double shell_density_per_m2 = 400;      ///< samples of the prior's shell (floor, walls, roof, pillars) (default 400)
  std::vector<double> anchor_correspondence_m = {0.5, 0.2, 0.1, 0.05, 0.02};  ///< pairing distances, one stage each
  int anchor_level = 1;                   ///< pyramid level whose points anchor the block (default 1)
  int anchor_max_points = 200000;         ///< points of the block used to anchor it (default 200000)
  double anchor_normal_deg = 20;          ///< a point pairs with a shell sample only if their normals agree within this (default 20)
  bool per_scan_shell = true;             ///< each scan's own fit on the shell joins the final graph (default true)
  int anchor_min_inliers = 500;           ///< fewer shell inliers: the block is not anchored, its scans fail (default 500)

  int num_threads = 2;                    ///< worker threads (links in parallel) (default 2)

  /// Throws std::invalid_argument naming the key of the first bad value.
  void checkValid() const;
};

/// Declares [registration].
void declare(params::Schema& s, RegistrationConfig& c);

}  // namespace ess::registration
