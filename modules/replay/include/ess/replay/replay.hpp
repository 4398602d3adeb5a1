#pragma once
// Dataset replay (issue #16 item 1): a recorded mission (datasets/replay/<name>/: its LCM log,
// its parameter files over the repository's, its golden outputs) fed through ess-slam's core and
// ess-planner's node in lockstep over one memq:// bus, in log order, with no network and no clock:
// the same inputs give the same outputs. The recorded LOCALIZATION_POSE and NEXT_SP_REPLY are
// not fed (the replayed localization and planner make their own); GROUND_TRUTH_POSE is read by
// the replay only, for the evaluation (never by the localization or the planner). The outputs
// (trajectory, SP choices, map statistics) are compared with the golden ones within the
// dataset's tolerances; every difference is a readable line. With the mission's terrestrial
// scans in the dataset, the installation check (ess-check's computeCheck) runs on them placed at
// the replayed localization's poses, and its verdicts per object are golden outputs too.

#include "ess/common/json.hpp"

#include <string>
#include <vector>

namespace ess::replay {

/// datasets/replay/<name>/dataset.ini, paths resolved against the dataset's directory.
struct Dataset {
  std::string dir, name, description;
  std::string world_dir;       ///< the prior (and the start pose)
  std::string log;             ///< the LCM log
  std::string nodes_params;    ///< the processes' parameters (@include of params/deploy/... plus the dataset's)
  std::string ess_params;      ///< the mission's ([pk], [nbs], [offline])
  std::string golden;          ///< the golden outputs (golden.json)
  std::string scans;           ///< the mission's terrestrial scans (a directory; "" none: no check)
  std::string truth;           ///< the disturbed world or ground_truth.csv the hall was (evaluation only; "" none)
  std::string check_params;    ///< the installation check's parameters (params/check.ini)
  double pose_m = 0.05;        ///< tolerance of the trajectory's positions (and the ATE)
  double yaw_deg = 1.0;        ///< of its headings
  double sp_m = 0.05;          ///< of the SPs' positions
  double count_fraction = 0.02;///< of counts (poses, map points, model voxels)
  double trajectory_step_s = 1.0;  ///< the golden trajectory keeps one pose per this much time
  double offset_m = 0.005;     ///< of the check's estimated object offsets
};
/// Reads DIR/dataset.ini; throws ess::ParseError naming the file and line.
Dataset readDataset(const std::string& dir);
/// dataset.ini's keys with their units and meanings (ess-replay --print-params).
std::string printDataset(const std::string& dir);

struct ReplayOptions {
  std::string nodes_params;    ///< instead of the dataset's ("" keeps it)
  std::string ess_params;      ///< instead of the dataset's
  std::string check_params;    ///< instead of the dataset's
};
/// Replays the dataset; the outputs as JSON ("format": "ess-replay 1").
Json runReplay(const Dataset& d, const ReplayOptions& opt = {});

/// Every difference of `now` from `golden` beyond the dataset's tolerances, one readable line
/// each ("planner SP 2 (nbs): golden (4.46, 0.10) scanned, now (3.20, 1.05) scanned: 1.38 m
/// apart, tolerance 0.05 m"); empty when they agree.
std::vector<std::string> compareReplay(const Json& golden, const Json& now, const Dataset& d);

/// A recording cut down for a dataset: only the channels matching `channels` (a regular
/// expression), and of LIDAR_SCAN only every `lidar_every`-th.
struct TrimOptions {
  std::string channels = ".*";
  int lidar_every = 1;
};
struct TrimReport {
  long events_in = 0, events_out = 0, lidar_in = 0, lidar_out = 0;
  std::uintmax_t bytes_out = 0;
};
/// Reads the logs `in` (in order: lcm.log, lcm.1.log, ...) and writes `out` atomically.
TrimReport trimLog(const std::vector<std::string>& in, const std::string& out, const TrimOptions& opt);

}  // namespace ess::replay
