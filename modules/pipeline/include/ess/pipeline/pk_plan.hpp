#pragma once
// `ess-plan`: a prior world (directory or .bt) + params/ess.ini -> the PK phase's run directory
// (ordered SPs, paths, visibility sets, pictures, summary.json).

#include "ess/common/json.hpp"
#include "ess/common/progress.hpp"
#include "ess/pk/pk_phase.hpp"
#include "ess/raycast/state_grid.hpp"

#include <memory>
#include <string>
#include <vector>

namespace ess::pipeline {

/// Parameters of ess-plan: the PK config plus how to build the prior model.
struct PlanParams {
  pk::PkConfig pk;
  double resolution_m = 0.1;  ///< voxel edge of the prior model when built from a world directory
  bool start_from_params = false;  ///< start_x_m/start_y_m given in the file (else world.ini)
};

/// Reads [pk] and [scanner.terrestrial] of an INI file (MRPT convention). Unknown enum values and
/// non-numbers are ess::ParseError naming the file and key; range checks throw
/// std::invalid_argument via PkConfig::checkValid.
PlanParams readPlanParams(const std::string& ini_path);

/// The prior model and where it came from.
struct PriorModel {
  std::unique_ptr<raycast::StateGrid> grid;
  Eigen::Vector2d start_xy{Eigen::Vector2d::Zero()};
  bool has_start = false;
  std::string source;
};
/// From a world directory (layout + templates, voxelized at `resolution_m`) or an OctoMap .bt.
PriorModel loadPrior(const std::string& path, double resolution_m);

/// The names of the files runPlan may write into its run directory (pictures included).
const std::vector<std::string>& planOutputs();

/// Runs the PK phase and writes every output into `run_dir` (which must exist). Returns the
/// summary, also merged into `summary_path` (default run_dir/summary.json) with the keys already
/// there kept.
Json runPlan(const PriorModel& prior, const PlanParams& params, const std::string& run_dir,
             const ProgressFn& progress = {}, const std::string& summary_path = "");

}  // namespace ess::pipeline
