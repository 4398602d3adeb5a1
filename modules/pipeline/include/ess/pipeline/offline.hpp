#pragma once
// `ess-offline`: one scanning mission without the robot (Sec. 4.2): a point scanner placed
// exactly at each scanning position, scans simulated by ray tracing the ground-truth mesh, the
// LiDAR feeding the dynamic model, the static model estimated from it, and the coverage scores
// after every scan.

#include "ess/common/json.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/nbs/nbs.hpp"
#include "ess/pipeline/pk_plan.hpp"

#include <functional>
#include <string>
#include <vector>

namespace ess::pipeline {

enum class Strategy { EssWithPk, EssWithoutPk, Frontier };
Strategy parseStrategy(const std::string& s);  ///< "ess_pk", "ess_nopk", "frontier"
const char* toString(Strategy s);

struct OfflineParams {
  PlanParams plan;                  ///< [pk] and [scanner.terrestrial] (PK, resolution)
  nbs::NbsConfig nbs;               ///< [nbs]
  Strategy strategy = Strategy::EssWithPk;
  int total_scans = 25;             ///< scans in all (Tab. 4.6 experiments: 25-40)
  int pk_sps = 15;                  ///< SPs planned in the PK phase (ess_pk)
  int ang_comb = 0;                 ///< Tab. 4.4: 0, 1 or 2
  double sensor_height_m = 1.0;     ///< both scanners
  double terrestrial_res_deg = 0;   ///< > 0 replaces the Ang comb's terrestrial resolution
  bool save_scans = true;           ///< write each terrestrial scan (PLY with pose)
  bool return_to_start = true;      ///< on a low gain go back to the start once and go on from there
  std::uint64_t seed = 1;           ///< scan noise and NBS sampling
  double time_budget_s = 0;         ///< simulated mission time after which no new scan starts (0: none)
  double robot_speed_mps = 0.5;     ///< simulated driving speed, m/s (the Husky: up to 1 m/s)
  double scan_duration_s = 180;     ///< simulated duration of one terrestrial scan, s
  nbs::IntegrateOptions lidar;      ///< dynamic-model integration (operator filter, eraser)
  bool static_carve_unknown = false; ///< see nbs::StaticEstimateOptions and params/ess.ini
  double lidar_spacing_m = 1.0;     ///< m, LiDAR scans while driving, one per this much path (0: at SPs only)
  bool gain_lidar_free = true;      ///< [nbs] count the gain in nbs::gainModel (LiDAR-free air passed)
  bool nbs_division = false;        ///< Sec. 3.4.7 variant 2: NBS parts one after another ([pk] parts_x/y)
};

/// Reads [offline] and [nbs] (and [pk], [scanner.terrestrial]) of an INI file.
OfflineParams readOfflineParams(const std::string& ini_path);

struct ScanRecord {
  int index = 0;              ///< 1-based
  std::string phase;          ///< pk, start, nbs, frontier, revisit
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  double path_m = 0;          ///< cumulative path length when the scan starts
  std::size_t gain = 0;       ///< predicted gain (NBS) or PK predicted new voxels
  double decision_s = 0;      ///< time of the decision that chose this position (NBS/frontier)
  std::size_t terrestrial_points = 0, lidar_points = 0;
  double S_terrestrial = 0, SM_terrestrial = 0, S_lidar = 0, SM_lidar = 0;
  std::string scan_file;      ///< relative to the run directory
  int part = -1;              ///< NBS model part the SP was chosen in (nbs_division), -1 none
};

struct OfflineResult {
  std::vector<ScanRecord> scans;
  double path_length_m = 0;   ///< including the return to the start
  bool returned_to_start_early = false;
  double mean_decision_s = 0;
  double mission_time_s = 0;  ///< simulated: path / speed + scans x scan duration
  std::string stop_reason;
};

/// Runs one mission. `prior_dir` and `truth_dir` are world directories (the truth usually a
/// disturbed copy of the prior). Writes into `run_dir` (created): scans/, sps.csv, metrics.csv,
/// dynamic.bt, static.bt, terrestrial.bt, mission_path.png, coverage.png, summary.json.
/// `progress(done, total)` counts scans.
OfflineResult runOffline(const std::string& prior_dir, const std::string& truth_dir, const OfflineParams& params,
                         const std::string& run_dir, const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace ess::pipeline
