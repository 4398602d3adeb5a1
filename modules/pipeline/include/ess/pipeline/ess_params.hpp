#pragma once
// params/ess.ini declared once: [pk], [nbs], [offline] and the shared sensor sections it includes
// from params/robot.ini ([robot], [scanner.terrestrial], [scanner.lidar]). ess-plan and
// ess-offline read the same file, so each reads (and checks) all of it.

#include "ess/common/params.hpp"
#include "ess/mission/config.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pk_plan.hpp"
#include "ess/sim/sensor_config.hpp"

#include <optional>
#include <string>

namespace ess::pipeline {

struct EssParams {
  sim::SensorsConfig sensors;        ///< [robot], [scanner.terrestrial], [scanner.lidar]
  double resolution_m = 0.1;         ///< [pk] voxel edge of the models built from a world directory
  std::optional<double> start_x_m, start_y_m;  ///< [pk] start (default: the world's)
  mission::MissionConfig mission;    ///< [pk] (mission.pk), [nbs], [offline]
  bool save_scans = true;            ///< [offline]
  double lidar_spacing_m = 1.0;      ///< [offline]
  PoseErrorModel pose_error;         ///< [offline] pose_error_*

  /// What ess-plan uses: [pk] with the footprint radius of [robot] and the terrestrial scanner
  /// of [scanner.terrestrial] at its [robot] mount height.
  PlanParams plan() const;
  /// What ess-offline uses.
  OfflineParams offline() const;
};

void declare(params::Schema& s, EssParams& p);

/// Reads a whole params/ess.ini (errors name FILE:LINE; unknown keys are errors).
EssParams readEssParams(const std::string& path);

}  // namespace ess::pipeline
