#pragma once
#include "ess/check_job/check_job.hpp"
#include "ess/common/json.hpp"

#include <cstddef>
#include <string>

namespace ess::bench {
/// The whole installation check (ess-check's job) of the default factory: the 'nine' disturbed
/// factory (seed 1) scanned at the 25 SPs of the demo mission (0.1-deg terrestrial scans at 1 m,
/// simulated with Embree and written as PLY into the scratch directory: the setup, not timed), then
/// reading the 25 scans, the density step and the registration step. Keys check_factory.*:
/// seconds (the whole job, target 60), read_s, density_s, registration_s, setup_s, scans, points,
/// accuracy@0.02, sensitivity@0.02, median_xy_error_m, p90_xy_error_m, not_enough_data, peak_rss_mb.
/// Then the PCL ICP baseline (not in `seconds`) on the first 40 judged objects by name, the same
/// reference clouds, measured points and start for both: project_icp_s, pcl_icp_s (point-to-point),
/// pcl_icp_point_to_plane_s, icp_speedup_vs_pcl (= pcl_icp_s / project_icp_s),
/// icp_speedup_vs_pcl_point_to_plane, pcl_icp_objects, pcl_icp_points, icp_median_xy_diff_m
/// (project vs PCL), *_median_xy_error_m / *_p90_xy_error_m of each against the ground truth,
/// *_index_s (building the reference cloud's index, part of the times), icp_align_speedup_vs_pcl*
/// (without the index), *_mean_iterations, pcl_icp*_at_max_iterations.
Json benchCheckFactory(const std::string& source_dir, const std::string& scratch_dir);

/// The check of a real hall (issue #17): the default factory disturbed with the 'real' preset
/// (seed 1: re-posed manipulators, removed and added objects, shifts), the default offline mission
/// on it (params/ess.ini, as ess-offline; ~5-8 min on 2 cores), then ess-check's job with the truth.
/// Keys check_real.*: mission_s, seconds (the check), read_s, density_s, registration_s,
/// evidence_s, missing, unexpected, configuration_differs, not_enough_data, accuracy@..., the
/// findings against the truth (missing_tp/fp/fn, configuration_tp/fp/fn, added_found, ...), and
/// the targets beside the measured values: reposed_bases_right (of reposed), removed_missing (of
/// removed), added_0_3m_found (of added_0_3m), false_shifted (target 0).
Json benchCheckReal(const std::string& source_dir, const std::string& scratch_dir);

/// What runCheckedOfflineMission measured: the mission's scans, the three steps' wall seconds and
/// the check's result.
struct CheckedMission {
  std::size_t scans = 0;
  double mission_s = 0, registration_s = 0, check_s = 0;
  checkjob::CheckJobResult check;
};
/// scripts/demo's offline steps on a truth world: the default offline mission (params/ess.ini of
/// `source_dir`) into `run_dir`, its scans registered (params/register.ini) into
/// `run_dir`/registration, then ess-check's job with `check_params` and the truth into `check_dir`.
CheckedMission runCheckedOfflineMission(const std::string& source_dir, const std::string& prior_dir, const std::string& truth_dir,
                                        const std::string& run_dir, const std::string& check_dir,
                                        const checkjob::CheckParams& check_params);
}  // namespace ess::bench
