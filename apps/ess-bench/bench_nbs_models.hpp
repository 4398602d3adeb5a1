#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// Dynamic model integration (nbs::DynamicModel::integrateScan) on the default factory at 0.1 m:
/// OS0-128 scans (2048 x 128 beams, 90 deg vertical, 50 m) synthesized with the dense ray caster
/// against the voxelized factory from 10 points along the first aisle (start (-22.95, -14.95, 1.0),
/// 1 m steps in x), integrated one after the other into one fresh model (the 10th scan runs the
/// eraser). Keys lidar_integrate.*: median ms per scan, OctoMap insertPointCloud on the first scan
/// (the baseline), their ratio, agreement of the single-scan models with OctoMap's.
Json benchLidarIntegrate(const std::string& source_dir);
/// The approximated static model update (nbs::estimateStaticScans) for 3 of those points after the
/// 10 scans are integrated (0.6-60 m). Keys static_estimate.*: seconds per SP, the
/// visibility3DReverse time for one SP on the same model (the test alone, no model writes).
Json benchStaticEstimate(const std::string& source_dir);
/// The planner's state file (issue #16): a MissionCore over the factory grid at 0.1 m after the 10
/// scans and the start scan's static estimate; saveState (zlib), the fsync'd atomic write and
/// restoreState into a new core, medians of 5. Keys planner_state.*: bytes against the raw
/// models, ms, restored_identical, and beside them the integration of one sweep (ms, the baseline
/// a state write every state_every_sweeps sweeps is amortised against).
Json benchPlannerState(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
