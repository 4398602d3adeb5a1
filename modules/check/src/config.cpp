#include "ess/check/config.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace ess::check {

void declare(params::Schema& s, CheckConfig& c) {
  using params::fraction;
  using params::nonNegative;
  using params::positive;
  s.section("check", "The installation check (Sec. 3.6.2, 4.1.3, 4.3); docs/check.md describes the method.");
  // measured cloud
  s.number("voxel_m", c.voxel_m, "m", positive(), "voxel edge of the centroid downsampling of the merged scans");
  s.number("floor_band_m", c.floor_band_m, "m", nonNegative(), "points below this height are floor and dropped");
  s.number("shell_band_m", c.shell_band_m, "m", nonNegative(),
           "points this close to a wall or a pillar (world.ini) are hall shell and dropped");
  s.number("crop_margin_m", c.crop_margin_m, "m", nonNegative(),
           "x-y margin around an object's prior bounding box for its crop (the largest shift found without the coarse "
           "search's help; keep >= coarse_window_m)");
  s.number("crop_margin_z_m", c.crop_margin_z_m, "m", nonNegative(), "margin above an object's prior bounding box");
  // reference clouds
  s.number("icp_reference_density_per_m2", c.icp_reference_density_per_m2, "1/m^2", positive(),
           "surface samples (with face normals) of each object's ICP model (2500: 1 per 4 cm^2)");
  s.number("density_reference_density_per_m2", c.density_reference_density_per_m2, "1/m^2", positive(),
           "samples of the density step (10000: 1 per cm^2, the reference cloud of App. A.3)");
  s.count("seed", c.seed, "integer", "seed of the surface sampling and the point subsampling");
  // ICP
  s.integer("icp_max_iterations", c.icp_max_iterations, "count", 1, 100000, "iterations per ICP run (point-to-plane, Gauss-Newton with Huber weights)");
  s.number("icp_max_correspondence_m", c.icp_max_correspondence_m, "m", positive(), "first pairing distance (shrinks as ICP converges)");
  s.number("icp_min_correspondence_m", c.icp_min_correspondence_m, "m", positive(), "last pairing distance");
  s.number("icp_convergence_m", c.icp_convergence_m, "m", positive(), "an update smaller than this counts as converged");
  s.integer("icp_max_points", c.icp_max_points, "count", 10, 100000000, "measured points (random subset) used by ICP per object");
  s.number("icp_damping", c.icp_damping, "unitless", nonNegative(),
           "Levenberg damping relative to the mean diagonal; keeps directions the data do not constrain (a cylinder's "
           "yaw, a wall's slide) at zero");
  s.number("inlier_distance_m", c.inlier_distance_m, "m", positive(), "a point this close to the model surface (point-to-plane) is an inlier");
  // coarse search
  s.number("coarse_below_fitness", c.coarse_below_fitness, "unitless", fraction(),
           "run the coarse x, y, yaw search when ICP's fitness (inlier fraction) is below");
  s.number("coarse_window_m", c.coarse_window_m, "m", nonNegative(), "+- search window in x and y around the prior pose");
  s.number("coarse_step_m", c.coarse_step_m, "m", positive(), "grid step in x and y");
  s.scaled("coarse_yaw_window_deg", c.coarse_yaw_window_rad, M_PI / 180, "deg", nonNegative(), "+- yaw window");
  s.scaled("coarse_yaw_step_deg", c.coarse_yaw_step_rad, M_PI / 180, "deg", positive(), "yaw step");
  s.integer("coarse_max_points", c.coarse_max_points, "count", 10, 100000000, "measured points scored per hypothesis");
  s.integer("coarse_candidates", c.coarse_candidates, "count", 1, 1000, "best separated hypotheses refined by ICP");
  s.number("wide_window_m", c.wide_window_m, "m", nonNegative(),
           "+- x-y window of the wide search, which runs when the coarse one still fits poorly (far moves such as the "
           "'medium' preset's, N(0, 0.25 m^2)); it crops the measured cloud this much wider and scores a coarser grid "
           "(yaw steps doubled); 0 = off");
  s.number("wide_below_fitness", c.wide_below_fitness, "unitless", fraction(), "run the wide search when the best fitness so far is below");
  s.number("wide_step_m", c.wide_step_m, "m", positive(), "grid step of the wide search (hypotheses scored within half of it)");
  s.boolean("icp_model_exterior_only", c.icp_model_exterior_only,
            "ICP models hold only the template's outer surface: a sample from which no ray escapes the object on either "
            "side of its face (a face part inside the solid, such as a closet's body face behind its door, 2 cm behind "
            "the door's face) is dropped, since no scanner sees it and ICP could slide the door onto it");
  // neighbours
  s.boolean("exclude_neighbour_points", c.exclude_neighbour_points, "drop crop points that a neighbouring object explains better");
  s.number("neighbour_claim_m", c.neighbour_claim_m, "m", nonNegative(),
           "a point within this of a neighbour's surface and nearer to it than to the object's own surface belongs to "
           "the neighbour");
  s.boolean("second_pass", c.second_pass, "redo the claims with the neighbours' estimated poses (second pass)");
  // not enough data
  s.integer("min_inliers", c.min_inliers, "count", 0, 1000000000, "inliers needed (else: not enough data, never in place)");
  s.number("min_seen_fraction", c.min_seen_fraction, "unitless", fraction(), "fraction of the object's surface samples seen");
  s.number("min_fitness", c.min_fitness, "unitless", fraction(), "inlier fraction of the object's measured points");
  s.number("min_xy_constraint", c.min_xy_constraint, "points", nonNegative(),
           "smallest eigenvalue of sum(n_xy n_xy^T) over the inliers (1 cm thinned): how many points' worth of "
           "constraint the data give in the worst x-y direction");
  s.number("seen_distance_m", c.seen_distance_m, "m", positive(), "a model sample this close to a measured point counts as seen");
  // articulated equipment
  s.number("config_deviation_m", c.config_deviation_m, "m", positive(),
           "articulated templates (templates/<name>.parts.ini): a measured point above the base farther than this "
           "from the template's surface, at the base's estimated pose, deviates");
  s.number("config_differs_fraction", c.config_differs_fraction, "unitless", fraction(),
           "\"configuration differs\" when at least this fraction of the points above the base deviates");
  s.integer("config_min_points", c.config_min_points, "count", 1, 1000000000, "points above the base needed to compare the configuration");
  // missing equipment
  s.integer("ray_stride", c.ray_stride, "count", 1, 1000000,
            "every ray_stride-th point of each scan is cast from the scan's pose through the prior objects' surfaces");
  s.number("ray_tolerance_m", c.ray_tolerance_m, "m", positive(),
           "a return within this of the first prior surface on its ray hit that surface; farther beyond it, the ray "
           "passed through where the surface should be");
  s.integer("missing_min_rays", c.missing_min_rays, "count", 1, 1000000000,
            "rays through an unjudged object's prior surface needed to call it missing (else: not enough data)");
  s.number("missing_through_fraction", c.missing_through_fraction, "unitless", fraction(),
           "of the rays that reached the object's prior surface (through or hit), at least this fraction passed through");
  s.number("relocated_min_fitness", c.relocated_min_fitness, "unitless", fraction(),
           "an object whose prior place is seen through (missing_min_rays, missing_through_fraction) but which a fit "
           "found elsewhere is there only when that fit's fitness reaches this; else it is missing (the search "
           "fitted its template to other geometry)");
  s.number("relocated_min_seen_fraction", c.relocated_min_seen_fraction, "unitless", fraction(),
           "... and when the fit sees at least this fraction of the object's surface");
  // unexpected equipment
  s.number("unexpected_voxel_m", c.unexpected_voxel_m, "m", positive(), "voxel of the hall-wide occupancy for unexpected equipment");
  s.integer("unexpected_stride", c.unexpected_stride, "count", 1, 1000000, "every n-th point of a scan enters the hall-wide occupancy");
  s.number("unexpected_distance_m", c.unexpected_distance_m, "m", positive(),
           "an occupied voxel farther than this from every object's surface (at its estimated pose when judged) is "
           "unexplained");
  s.number("unexpected_floor_band_m", c.unexpected_floor_band_m, "m", nonNegative(), "points below this height are floor");
  s.number("unexpected_shell_band_m", c.unexpected_shell_band_m, "m", nonNegative(),
           "points this close to a wall, a pillar or the roof are hall shell");
  s.integer("unexpected_min_points", c.unexpected_min_points, "count", 1, 1000000000, "scan points an unexplained cluster needs to be reported");
  s.number("unexpected_min_size_m", c.unexpected_min_size_m, "m", nonNegative(),
           "an unexplained cluster is reported when its largest extent (footprint or height) reaches this");
  // density
  s.number("density_max_m", c.density_max_m, "m", positive(),
           "density distances are capped here; at the cap a reference point counts as unseen (Fig. 3.10, 4.17)");
  s.number("density_map_cell_m", c.density_map_cell_m, "m", positive(), "cell of the top-view heat map");
  s.number("density_histogram_bin_m", c.density_histogram_bin_m, "m", positive(), "histogram bin");
  // classification
  s.numbers("thresholds_m", c.thresholds_m, "m", positive(), "thresholds; shifted when |dx| or |dy| exceeds one (Sec. 3.6.2, 4.3.3)");
  s.numbers("borders_m", c.borders_m, "m", positive(), "ground-truth class borders (truly shifted when |dx| or |dy| > border)");
  s.integer("num_threads", c.num_threads, "count", 1, 256, "worker threads");
  s.check([&c] {
    if (c.icp_min_correspondence_m > c.icp_max_correspondence_m)
      throw std::invalid_argument("icp_min_correspondence_m must be <= icp_max_correspondence_m");
    if (c.density_histogram_bin_m > c.density_max_m)
      throw std::invalid_argument("density_histogram_bin_m must be <= density_max_m");
  });
}

void CheckConfig::checkValid() const {
  CheckConfig copy = *this;
  params::Schema s;
  declare(s, copy);
  s.validate();
}

}  // namespace ess::check
