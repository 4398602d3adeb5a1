#include "ess/check/config.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace ess::check {
namespace {
void positive(double v, const char* name) {
  if (!(v > 0) || !std::isfinite(v)) throw std::invalid_argument(std::string(name) + " must be > 0");
}
void nonNegative(double v, const char* name) {
  if (!(v >= 0) || !std::isfinite(v)) throw std::invalid_argument(std::string(name) + " must be >= 0");
}
}  // namespace

void CheckConfig::checkValid() const {
  positive(voxel_m, "voxel_m");
  nonNegative(floor_band_m, "floor_band_m");
  nonNegative(shell_band_m, "shell_band_m");
  nonNegative(crop_margin_m, "crop_margin_m");
  nonNegative(crop_margin_z_m, "crop_margin_z_m");
  positive(icp_reference_density_per_m2, "icp_reference_density_per_m2");
  positive(density_reference_density_per_m2, "density_reference_density_per_m2");
  if (icp_max_iterations < 1) throw std::invalid_argument("icp_max_iterations must be >= 1");
  positive(icp_max_correspondence_m, "icp_max_correspondence_m");
  positive(icp_min_correspondence_m, "icp_min_correspondence_m");
  if (icp_min_correspondence_m > icp_max_correspondence_m)
    throw std::invalid_argument("icp_min_correspondence_m must be <= icp_max_correspondence_m");
  positive(icp_convergence_m, "icp_convergence_m");
  if (icp_max_points < 10) throw std::invalid_argument("icp_max_points must be >= 10");
  nonNegative(icp_damping, "icp_damping");
  positive(inlier_distance_m, "inlier_distance_m");
  nonNegative(coarse_window_m, "coarse_window_m");
  positive(coarse_step_m, "coarse_step_m");
  nonNegative(coarse_yaw_window_rad, "coarse_yaw_window_rad");
  positive(coarse_yaw_step_rad, "coarse_yaw_step_rad");
  if (coarse_max_points < 10) throw std::invalid_argument("coarse_max_points must be >= 10");
  nonNegative(wide_window_m, "wide_window_m");
  positive(wide_step_m, "wide_step_m");
  if (!(wide_below_fitness >= 0 && wide_below_fitness <= 1)) throw std::invalid_argument("wide_below_fitness must be in [0, 1]");
  if (coarse_candidates < 1) throw std::invalid_argument("coarse_candidates must be >= 1");
  nonNegative(neighbour_claim_m, "neighbour_claim_m");
  if (min_inliers < 0) throw std::invalid_argument("min_inliers must be >= 0");
  if (!(min_seen_fraction >= 0 && min_seen_fraction <= 1)) throw std::invalid_argument("min_seen_fraction must be in [0, 1]");
  if (!(min_fitness >= 0 && min_fitness <= 1)) throw std::invalid_argument("min_fitness must be in [0, 1]");
  nonNegative(min_xy_constraint, "min_xy_constraint");
  positive(seen_distance_m, "seen_distance_m");
  positive(density_max_m, "density_max_m");
  positive(density_map_cell_m, "density_map_cell_m");
  positive(density_histogram_bin_m, "density_histogram_bin_m");
  if (density_histogram_bin_m > density_max_m) throw std::invalid_argument("density_histogram_bin_m must be <= density_max_m");
  if (thresholds_m.empty()) throw std::invalid_argument("thresholds_m must not be empty");
  for (double t : thresholds_m) positive(t, "thresholds_m");
  if (borders_m.empty()) throw std::invalid_argument("borders_m must not be empty");
  for (double b : borders_m) positive(b, "borders_m");
  if (num_threads < 1) throw std::invalid_argument("num_threads must be >= 1");
}

}  // namespace ess::check
