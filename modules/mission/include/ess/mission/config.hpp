#pragma once
// What an ESS mission needs to know besides the prior model and the start (Sec. 3.4, 4.2): the
// strategy, the scan budget, the PK and NBS settings, the terrestrial scanner and the simulated
// time budget. Values only; the INI reader lives with the programs (pipeline::readOfflineParams).

#include "ess/nbs/dynamic_model.hpp"
#include "ess/nbs/nbs.hpp"
#include "ess/pk/pk_phase.hpp"
#include "ess/raycast/scanner_model.hpp"

#include <cstdint>
#include <string>

namespace ess::mission {

/// How the SPs are chosen: ESS with the Prior-Knowledge phase (Sec. 3.4.1), ESS from the start
/// scan alone, or the frontier baseline (Sec. 2.6).
enum class Strategy { EssWithPk, EssWithoutPk, Frontier };
Strategy parseStrategy(const std::string& s);  ///< "ess_pk", "ess_nopk", "frontier"
const char* toString(Strategy s);

struct MissionConfig {
  Strategy strategy = Strategy::EssWithPk;
  int total_scans = 25;              ///< scans in all (Tab. 4.6 experiments: 25-40)
  int pk_sps = 15;                   ///< SPs planned in the PK phase (ess_pk)
  pk::PkConfig pk;                   ///< [pk]: the PK phase; parts_x/parts_y also divide the NBS phase
  nbs::NbsConfig nbs;                ///< [nbs]
  bool gain_lidar_free = true;       ///< count the gain in nbs::gainModel (LiDAR-free air passed)
  bool nbs_division = false;         ///< Sec. 3.4.7 variant 2: NBS parts one after another (pk.parts_x/y)
  bool return_to_start = true;       ///< on a low gain go back to the start once and go on from there
  bool static_carve_unknown = false; ///< see nbs::StaticEstimateOptions
  nbs::IntegrateOptions lidar;       ///< dynamic-model integration of the LiDAR (operator filter, eraser, range)
  /// The terrestrial scanner: NBS gain rays and static-estimate ranges; its sensor_height_m is
  /// also the PK phase's scanner height.
  raycast::ScannerModel terrestrial = raycast::ScannerModel::terrestrial(0.1, 1.0);
  std::uint64_t seed = 1;            ///< NBS sampling (the offline driver: also the scan noise)
  double time_budget_s = 0;          ///< mission time after which no new scan starts (0: none)
  double robot_speed_mps = 0.5;      ///< driving speed for the mission time, m/s (the Husky: up to 1 m/s)
  double scan_duration_s = 180;      ///< duration of one terrestrial scan for the mission time, s

  /// Throws std::invalid_argument naming the first bad value (NBS config included).
  void checkValid() const;
};

}  // namespace ess::mission
