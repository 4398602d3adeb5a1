// params/check.ini -> CheckParams: every key of [check] and [report] (documented in the file).
#include "ess/check_job/check_params.hpp"

#include "ess/common/error.hpp"
#include "ess/io/ini.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::checkjob {

CheckParams readCheckParams(const std::string& path) {
  const io::Ini ini(path);
  CheckParams p;
  auto& c = p.check;
  const std::string s = "check";
  c.voxel_m = ini.number(s, "voxel_m", c.voxel_m);
  c.floor_band_m = ini.number(s, "floor_band_m", c.floor_band_m);
  c.shell_band_m = ini.number(s, "shell_band_m", c.shell_band_m);
  c.crop_margin_m = ini.number(s, "crop_margin_m", c.crop_margin_m);
  c.crop_margin_z_m = ini.number(s, "crop_margin_z_m", c.crop_margin_z_m);
  c.icp_reference_density_per_m2 = ini.number(s, "icp_reference_density_per_m2", c.icp_reference_density_per_m2);
  c.density_reference_density_per_m2 = ini.number(s, "density_reference_density_per_m2", c.density_reference_density_per_m2);
  c.seed = ini.count(s, "seed", c.seed);
  c.icp_max_iterations = ini.integer(s, "icp_max_iterations", c.icp_max_iterations);
  c.icp_max_correspondence_m = ini.number(s, "icp_max_correspondence_m", c.icp_max_correspondence_m);
  c.icp_min_correspondence_m = ini.number(s, "icp_min_correspondence_m", c.icp_min_correspondence_m);
  c.icp_convergence_m = ini.number(s, "icp_convergence_m", c.icp_convergence_m);
  c.icp_max_points = ini.integer(s, "icp_max_points", c.icp_max_points);
  c.icp_damping = ini.number(s, "icp_damping", c.icp_damping);
  c.inlier_distance_m = ini.number(s, "inlier_distance_m", c.inlier_distance_m);
  c.coarse_below_fitness = ini.number(s, "coarse_below_fitness", c.coarse_below_fitness);
  c.coarse_window_m = ini.number(s, "coarse_window_m", c.coarse_window_m);
  c.coarse_step_m = ini.number(s, "coarse_step_m", c.coarse_step_m);
  c.coarse_yaw_window_rad = ini.number(s, "coarse_yaw_window_deg", c.coarse_yaw_window_rad * 180 / M_PI) * M_PI / 180;
  c.coarse_yaw_step_rad = ini.number(s, "coarse_yaw_step_deg", c.coarse_yaw_step_rad * 180 / M_PI) * M_PI / 180;
  c.coarse_max_points = ini.integer(s, "coarse_max_points", c.coarse_max_points);
  c.coarse_candidates = ini.integer(s, "coarse_candidates", c.coarse_candidates);
  c.wide_window_m = ini.number(s, "wide_window_m", c.wide_window_m);
  c.wide_step_m = ini.number(s, "wide_step_m", c.wide_step_m);
  c.wide_below_fitness = ini.number(s, "wide_below_fitness", c.wide_below_fitness);
  c.exclude_neighbour_points = ini.boolean(s, "exclude_neighbour_points", c.exclude_neighbour_points);
  c.neighbour_claim_m = ini.number(s, "neighbour_claim_m", c.neighbour_claim_m);
  c.second_pass = ini.boolean(s, "second_pass", c.second_pass);
  c.min_inliers = ini.integer(s, "min_inliers", c.min_inliers);
  c.min_seen_fraction = ini.number(s, "min_seen_fraction", c.min_seen_fraction);
  c.min_fitness = ini.number(s, "min_fitness", c.min_fitness);
  c.min_xy_constraint = ini.number(s, "min_xy_constraint", c.min_xy_constraint);
  c.seen_distance_m = ini.number(s, "seen_distance_m", c.seen_distance_m);
  c.density_max_m = ini.number(s, "density_max_m", c.density_max_m);
  c.density_map_cell_m = ini.number(s, "density_map_cell_m", c.density_map_cell_m);
  c.density_histogram_bin_m = ini.number(s, "density_histogram_bin_m", c.density_histogram_bin_m);
  c.thresholds_m = ini.numbers(s, "thresholds_m", c.thresholds_m);
  c.borders_m = ini.numbers(s, "borders_m", c.borders_m);
  c.num_threads = ini.integer(s, "num_threads", c.num_threads);
  p.report_threshold_m = ini.number("report", "threshold_m", p.report_threshold_m);
  p.report_border_m = ini.number("report", "border_m", p.report_border_m);
  try {
    c.checkValid();
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, std::string("[check] ") + e.what());
  }
  if (!(p.report_threshold_m > 0)) ini.fail("report", "threshold_m", ini.raw("report", "threshold_m"), "> 0");
  if (!(p.report_border_m > 0)) ini.fail("report", "border_m", ini.raw("report", "border_m"), "> 0");
  return p;
}

}  // namespace ess::checkjob
