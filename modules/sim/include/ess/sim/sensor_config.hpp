#pragma once
// The robot's sensors as every tool shares them: [robot] (footprint, mounts), [scanner.terrestrial]
// and [scanner.lidar]. The planner, the offline program, the simulated Husky, the Leica trigger
// and the renderer read these sections from one file (params/robot.ini, included by the others),
// so that each quantity has one value.

#include "ess/common/params.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/robot.hpp"

namespace ess::sim {

enum class LidarPattern {
  Grid,    ///< h_res_deg x v_res_deg over the field of view (the thesis's simulation, Tab. 4.4)
  Os0128,  ///< the Ouster OS0-128 beam pattern: 2048 columns x 128 rows over 90 deg
};

struct SensorsConfig {
  world::RobotConfig robot;
  /// Tab. 4.4 Ang comb 0: terrestrial 0.1/0.1 deg (BLK360 0.6-60 m, 360 x 300 deg).
  raycast::ScannerModel terrestrial = raycast::ScannerModel::terrestrial(0.1, 1.0);
  /// Tab. 4.4 Ang comb 0: LiDAR 0.2/0.7 deg (OS0 0.3-50 m, 360 x 90 deg).
  raycast::ScannerModel lidar = raycast::ScannerModel::lidar(0.2, 0.7, 1.0);
  LidarPattern lidar_pattern = LidarPattern::Grid;
  bool terrestrial_noise = true;  ///< BLK360 range noise
  ScanEffects terrestrial_effects = ScanEffects::terrestrialBlk360();  ///< pointing, losses, mixed pixels
  std::string terrestrial_dark_objects;  ///< space-separated object ids with dark_reflectivity ("": none)
  bool lidar_noise = true;        ///< OS0 range noise
};

/// The ids of [scanner.terrestrial] dark_objects ("3 17 40"); std::invalid_argument for a bad word.
std::vector<std::int32_t> darkObjects(const std::string& ids);

/// Declares [robot], [scanner.terrestrial] and [scanner.lidar].
void declare(params::Schema& s, SensorsConfig& c);

/// The scanners with their mount heights from [robot] and their noise models.
ScanSpec terrestrialSpec(const SensorsConfig& c);
ScanSpec lidarSpec(const SensorsConfig& c);

/// Thesis Tab. 4.4: sets both scanners' resolutions to Ang comb `index` (0, 1, 2), as the
/// experiment matrices do.
void applyAngComb(SensorsConfig& c, int index);

}  // namespace ess::sim
