#pragma once
// `ess-offline sweep`: an experiment matrix of offline missions (Sec. 4.2), resumable, with one
// CSV of per-scan metrics, the plots of Fig. 4.11-4.13 and a Markdown summary.

#include <functional>
#include <string>
#include <vector>

namespace ess::pipeline {

/// One run of the matrix.
struct SweepRun {
  std::string id;          ///< directory name, unique
  std::string variant;     ///< [variant.NAME]
  std::string world;       ///< prior world directory
  std::string disturbance; ///< small | medium | big | nine
  int ang_comb = 0;
  double sensor_height_m = 1.0;
  int seed = 1;
};

struct SweepSummary {
  std::size_t runs = 0, skipped = 0, done = 0;
  std::string csv, markdown;  ///< paths written
};

/// Expands the matrix of `matrix_ini` ([sweep] lists worlds, disturbances, ang_combs,
/// sensor_heights_m, seeds, variants; [variant.NAME] sections override [offline]/[pk] keys).
/// Throws ess::ParseError naming the file for a bad key, an unknown variant or a missing world.
std::vector<SweepRun> expandSweep(const std::string& matrix_ini);

/// Runs every run not yet finished (a run is finished when out_dir/<id>/summary.json exists) and
/// writes out_dir/results.csv, the plots and out_dir/summary.md. `progress(done, total, id)`.
SweepSummary runSweep(const std::string& matrix_ini, const std::string& out_dir,
                      const std::function<void(std::size_t, std::size_t, const std::string&)>& progress = {});

}  // namespace ess::pipeline
