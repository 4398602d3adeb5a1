#pragma once
// `ess-offline`: one scanning mission without the robot (Sec. 4.2): a point scanner placed
// exactly at each scanning position, scans simulated by ray tracing the ground-truth mesh, the
// LiDAR feeding the dynamic model, the static model estimated from it, and the coverage scores
// after every scan. The mission's decisions are mission::MissionCore's; runOffline is its driver
// (the robot: OfflineRobot) and writes the run directory.

#include "ess/common/json.hpp"
#include "ess/mission/mission_core.hpp"
#include "ess/pipeline/pk_plan.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/sim/sensor_config.hpp"

#include <functional>
#include <string>
#include <cstdint>
#include <vector>

namespace ess::pipeline {

using mission::Strategy;
using mission::parseStrategy;
using mission::toString;

/// The robot's error on the pose it writes with each terrestrial scan (issue #13): the scan is
/// simulated at the true pose, the file carries the true pose disturbed by zero-mean normals
/// (sigmas below; x and y each, roll and pitch each), seeded per scan. All 0: the true pose
/// (still written as "estimated").
struct PoseErrorModel {
  double xy_m = 0.03, z_m = 0.01;
  double yaw_deg = 0.5, rollpitch_deg = 0.05;
  bool isZero() const { return xy_m <= 0 && z_m <= 0 && yaw_deg <= 0 && rollpitch_deg <= 0; }
};
/// `true_pose` (scanner -> hall) disturbed by the model, from ess::Rng(seed): the translation
/// plus (N(0, xy), N(0, xy), N(0, z)), the rotation premultiplied by Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Isometry3d disturbedPose(const Eigen::Isometry3d& true_pose, const PoseErrorModel& e, std::uint64_t seed);

struct OfflineParams {
  /// [offline], [nbs] and [pk]: the mission itself. runOffline replaces its terrestrial scanner
  /// and LiDAR range by the simulated scanners' (missionConfigOf).
  mission::MissionConfig mission;
  double resolution_m = 0.1;        ///< [pk] voxel edge of the models
  sim::SensorsConfig sensors;       ///< [robot], [scanner.terrestrial], [scanner.lidar]: the simulated scanners
  bool save_scans = true;           ///< write each terrestrial scan (scans/scan_NN.pcd + .truth)
  double lidar_spacing_m = 1.0;     ///< m, LiDAR scans while driving, one per this much path (0: at SPs only)
  PoseErrorModel pose_error;        ///< [offline] pose_error_*: the error of the pose each scan file carries
};

/// Reads [offline] and [nbs] (and [pk], [scanner.terrestrial]) of an INI file.
OfflineParams readOfflineParams(const std::string& ini_path);

/// The simulated scanners of a mission: [scanner.terrestrial] and [scanner.lidar] at the [robot]
/// mounts (index -1: not necessarily one of Tab. 4.4's Ang combs).
sim::AngComb offlineScanners(const OfflineParams& params);
/// params.mission with the scanners' terrestrial model and LiDAR range: what the core is given.
mission::MissionConfig missionConfigOf(const OfflineParams& params, const sim::AngComb& scanners);

/// The worlds of an offline mission: the truth's mesh the scanners see and its voxel model (for
/// the scores only: surface voxels Occupied, the voxels a face only touches on their boundary
/// Unknown, so the scores leave them out; world::markBoundaryTouches), the prior model on the
/// same grid, the start of the prior world.
struct OfflineWorlds {
  sim::MeshScene truth_mesh;
  world::GridGeometry geometry;
  raycast::StateGrid truth, prior;
  Eigen::Vector2d start_xy{Eigen::Vector2d::Zero()};
};
OfflineWorlds loadOfflineWorlds(const std::string& prior_dir, const std::string& truth_dir, double resolution_m);

struct ScanRecord {
  int index = 0;              ///< 1-based
  std::string phase;          ///< pk, start, nbs, frontier, revisit
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  double path_m = 0;          ///< cumulative path length when the scan starts
  std::size_t gain = 0;       ///< predicted gain (NBS) or PK predicted new voxels
  double decision_s = 0;      ///< time of the decision that chose this position (NBS/frontier)
  std::size_t terrestrial_points = 0, lidar_points = 0;
  double S_terrestrial = 0, SM_terrestrial = 0, S_lidar = 0, SM_lidar = 0;
  /// The terms of S_M terrestrial (eq. 3.8, (H_o - M_f) / G_o): truth-occupied voxels measured
  /// occupied, truth-free voxels measured occupied, truth-occupied voxels.
  std::uint64_t H_o_terrestrial = 0, M_f_terrestrial = 0, G_o = 0;
  std::string scan_file;      ///< relative to the run directory
  int part = -1;              ///< NBS model part the SP was chosen in (nbs_division), -1 none
};

/// Where a mission's wall time went (steady clock, seconds; for the summary and the benchmark,
/// never for a decision).
struct MissionProfile {
  double setup_s = 0;        ///< worlds loaded and voxelized, the core built (the PK plan included)
  double simulation_s = 0;   ///< scans ray traced on the truth mesh (LiDAR while driving and at SPs, terrestrial)
  double integration_s = 0;  ///< scans into the models (dynamic model: core.onLidarScan; the terrestrial model)
  double static_s = 0;       ///< the static estimate (core.onTerrestrialScanDone)
  double gain_s = 0;         ///< the decisions (core.next(): NBS gains, frontier, paths)
  double scoring_s = 0;      ///< S and S_M after every scan (compareModels against the truth)
  double outputs_s = 0;      ///< trees, CSVs, pictures, scan files
  double total_s = 0;        ///< the whole mission (runOffline)
};

struct OfflineResult {
  std::vector<ScanRecord> scans;
  double path_length_m = 0;   ///< including the return to the start
  bool returned_to_start_early = false;
  double mean_decision_s = 0;
  double mission_time_s = 0;  ///< simulated: path / speed + scans x scan duration
  std::string stop_reason;
  MissionProfile profile;     ///< wall time per part (not a result: varies with the machine)
};
/// The profile as summary keys "profile.<part>_s".
Json profileJson(const MissionProfile& p);

/// Runs one mission. `prior_dir` and `truth_dir` are world directories (the truth usually a
/// disturbed copy of the prior). Writes into `run_dir` (created): mission.status (state = running
/// from the start, failed with the reason on an error), scans/, sps.csv, metrics.csv, dynamic.bt,
/// static.bt, terrestrial.bt, mission_path.png, coverage.png. The caller writes summary.json and
/// then markOfflineDone. `progress(done, total)` counts scans.
OfflineResult runOffline(const std::string& prior_dir, const std::string& truth_dir, const OfflineParams& params,
                         const std::string& run_dir, const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Every file and directory a mission writes into its run directory (offline.log aside).
const std::vector<std::string>& offlineOutputs();

/// Before a mission in `run_dir`: throws ess::IoError with what the directory holds and what to do
/// when it holds a finished mission (summary.json), an interrupted one (mission.status not done, or
/// scans without a summary: killed, SIGINT, a full disk) or a running one (its pid alive). With
/// `force` (not for a running one) the previous mission's outputs are removed instead: a clean
/// restart from scan 1, never old and new scans mixed.
/// With `resume`, an interrupted mission's scans are kept (and read back as the mission reaches
/// them: the same mission, without scanning again) and its other outputs removed.
void prepareOfflineRunDir(const std::string& run_dir, bool force, bool resume = false);
/// mission.status: state = done (after the caller wrote summary.json).
void markOfflineDone(const std::string& run_dir);

}  // namespace ess::pipeline
