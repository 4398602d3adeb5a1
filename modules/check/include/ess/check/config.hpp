#pragma once
// Parameters of the installation check, one struct, defaults in-class, SI units in the names.
// declare() gives each field's key, unit, range and meaning once (params/check.ini and
// --print-params come from it); the INI is read at the edge (the job), never here.

#include "ess/common/params.hpp"

#include <cstdint>
#include <vector>

namespace ess::check {

struct CheckConfig {
  // --- measured cloud --------------------------------------------------------------------
  double voxel_m = 0.005;        ///< voxel edge of the centroid downsampling of the merged scans (default 0.005)
  double floor_band_m = 0.02;    ///< points below this height are floor, dropped (default 0.02)
  double shell_band_m = 0.03;    ///< points this close to a wall or a pillar are shell, dropped (default 0.03)
  double crop_margin_m = 0.5;    ///< x-y margin around an object's prior box for its crop (default 0.5)
  double crop_margin_z_m = 0.1;  ///< margin above an object's prior box (default 0.1)

  // --- reference clouds ------------------------------------------------------------------
  double icp_reference_density_per_m2 = 2500;       ///< samples per m^2 of the ICP model (default 2500 = 1 / 4 cm^2)
  double density_reference_density_per_m2 = 10000;  ///< reference cloud of the density step (default 10000 = 1 / cm^2)
  std::uint64_t seed = 1;                           ///< surface sampling and subsampling (default 1)

  // --- ICP (point-to-plane, Gauss-Newton) -------------------------------------------------
  int icp_max_iterations = 40;                 ///< per run (default 40)
  double icp_max_correspondence_m = 0.10;      ///< first pairing distance, halved each stage (default 0.10)
  double icp_min_correspondence_m = 0.015;     ///< last pairing distance (default 0.015)
  double icp_convergence_m = 1e-5;             ///< stop when the update moves points less (default 1e-5)
  int icp_max_points = 3000;                   ///< measured points used per object (default 3000)
  double icp_damping = 1e-3;                   ///< Levenberg damping, keeps unobservable dofs at 0 (default 1e-3)
  double inlier_distance_m = 0.01;             ///< point-to-surface distance of an inlier (default 0.01)

  // --- coarse initial search (x, y, yaw) when the fitness is poor ------------------------
  double coarse_below_fitness = 0.85;          ///< run it when ICP's fitness is below (default 0.85)
  double coarse_window_m = 0.5;                ///< +- window in x and y around the prior (default 0.5)
  double coarse_step_m = 0.04;                 ///< grid step in x and y (default 0.04)
  double coarse_yaw_window_rad = 0.35;         ///< +- yaw window (default 0.35 = 20 deg)
  double coarse_yaw_step_rad = 0.0875;         ///< yaw step (default 0.0875 = 5 deg)
  int coarse_max_points = 400;                 ///< points scored per hypothesis (default 400)
  int coarse_candidates = 4;                   ///< best hypotheses refined by ICP (default 4)
  double wide_window_m = 2.0;                  ///< +- x-y window of the wide search, run when the coarse one
                                               ///< still fits poorly (far moves, 'medium'); 0 = off (default 2.0)
  double wide_below_fitness = 0.6;             ///< run the wide search below this fitness (default 0.6)
  double wide_step_m = 0.08;                   ///< grid step of the wide search (default 0.08)

  bool icp_model_exterior_only = true;         ///< ICP models hold only the outer surface: a face part hidden inside
                                               ///< the solid (a closet's body behind its door) is dropped (default true)

  // --- neighbours --------------------------------------------------------------------------
  bool exclude_neighbour_points = true;        ///< drop points explained by a neighbour (default true)
  double neighbour_claim_m = 0.03;             ///< a point this close to a neighbour's surface and closer to it
                                               ///< than to the object's own is the neighbour's (default 0.03)
  bool second_pass = true;                     ///< redo the claim with the neighbours' estimated poses (default true)

  // --- "not enough data" -----------------------------------------------------------------
  int min_inliers = 150;                       ///< inliers needed (default 150)
  double min_seen_fraction = 0.04;             ///< fraction of the surface seen (default 0.04)
  double min_fitness = 0.6;                    ///< inlier fraction of the crop (default 0.6)
  double min_xy_constraint = 15;               ///< smallest eigenvalue of sum(n_xy n_xy^T) over inliers
                                               ///< (points worth of x-y constraint) (default 15)
  double seen_distance_m = 0.015;              ///< a model sample within this of a measured point is seen (default 0.015)

  // --- articulated equipment (templates with a fixed base) ---------------------------------
  double config_deviation_m = 0.03;            ///< a measured point above the base farther than this from the
                                               ///< template's surface deviates (default 0.03)
  double config_differs_fraction = 0.2;        ///< configuration differs at this deviating fraction (default 0.2)
  int config_min_points = 50;                  ///< points above the base needed to compare (default 50)

  // --- missing equipment (ray evidence) ----------------------------------------------------
  int ray_stride = 16;                         ///< every ray_stride-th point of a scan is cast (default 16)
  double ray_tolerance_m = 0.1;                ///< a return within this of the prior surface hit it (default 0.1)
  int missing_min_rays = 20;                   ///< rays through the prior surface needed for "missing" (default 20)
  double missing_through_fraction = 0.8;       ///< of the rays reaching the surface, this many passed through (default 0.8)
  /// A fit whose object's prior place is seen through (the two figures above) is the object's
  /// new place only when it is this good; else the object is missing (defaults 0.8 and 0.15).
  double relocated_min_fitness = 0.8;
  double relocated_min_seen_fraction = 0.15;

  // --- unexpected equipment ----------------------------------------------------------------
  double unexpected_voxel_m = 0.04;            ///< voxel of the hall-wide occupancy (default 0.04)
  int unexpected_stride = 2;                   ///< every n-th scan point enters it (default 2)
  double unexpected_distance_m = 0.15;         ///< a voxel farther than this from every (estimated) object surface
                                               ///< is unexplained (default 0.15)
  double unexpected_floor_band_m = 0.05;       ///< points below are floor (default 0.05)
  double unexpected_shell_band_m = 0.1;        ///< points this close to a wall, pillar or the roof are shell (default 0.1)
  int unexpected_min_points = 40;              ///< scan points a cluster needs (default 40)
  double unexpected_min_size_m = 0.2;          ///< a cluster's largest extent must reach this (default 0.2)

  // --- density -----------------------------------------------------------------------------
  double density_max_m = 0.10;                 ///< distances are capped here; above = unseen (default 0.10)
  double density_map_cell_m = 0.25;            ///< heat-map cell (default 0.25)
  double density_histogram_bin_m = 0.002;      ///< histogram bin (default 0.002)

  // --- classification ---------------------------------------------------------------------
  std::vector<double> thresholds_m{0.005, 0.01, 0.02, 0.05};  ///< |dx| or |dy| above = shifted
  std::vector<double> borders_m{0.01, 0.02, 0.05};            ///< ground-truth class borders

  int num_threads = 2;                         ///< worker threads (default 2)

  /// Throws std::invalid_argument naming the first bad field (the ranges of declare()).
  void checkValid() const;
};

/// Declares [check].
void declare(params::Schema& s, CheckConfig& c);

}  // namespace ess::check
