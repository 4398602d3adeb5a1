#pragma once
// `ess-offline sweep`: an experiment matrix of offline missions (Sec. 4.2), resumable, with one
// CSV of per-scan metrics, the plots of Fig. 4.11-4.13 and a Markdown summary.

#include <functional>
#include <map>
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
  /// The missions' wall time (each run's profile.total_s), in all and per world directory name
  /// (seconds, runs): what a projection of a whole matrix from a slice starts from. Not in
  /// summary.md, which is the same whatever the engine.
  double mission_wall_s = 0;
  std::map<std::string, std::pair<double, int>> wall_by_world;
};

/// Expands the matrix of `matrix_ini` ([sweep] lists worlds, disturbances, ang_combs,
/// sensor_heights_m, seeds, variants; [variant.NAME] sections override [offline]/[pk] keys).
/// Throws ess::ParseError naming the file for a bad key, an unknown variant or a missing world.
std::vector<SweepRun> expandSweep(const std::string& matrix_ini);

/// Runs every run not yet finished (a run is finished when out_dir/<id>/summary.json exists) and
/// writes out_dir/results.csv, the plots and out_dir/summary.md. `progress(done, total, id)`.
/// `jobs` > 1 runs up to that many missions at once, each in a child process. Every run writes only
/// out_dir/<id>/ (and, shared and created atomically, its truth world under out_dir/worlds/), and
/// the merge reads the runs in the matrix's order, so results.csv, the plots and summary.md are
/// the same whatever the number of jobs or the engine (see writeSweepTasks). Throws after the
/// other runs have finished when a run failed.
SweepSummary runSweep(const std::string& matrix_ini, const std::string& out_dir,
                      const std::function<void(std::size_t, std::size_t, const std::string&)>& progress = {},
                      int jobs = 1);

/// Runs the run `id` of the matrix into out_dir/<id> unless it is finished (returns false then).
/// Throws ess::UsageError for an id the matrix does not have.
bool runSweepRun(const std::string& matrix_ini, const std::string& out_dir, const std::string& id);

/// Writes results.csv, the plots and summary.md from the finished runs; throws ess::IoError naming
/// how many runs (and the first) are not finished.
SweepSummary mergeSweep(const std::string& matrix_ini, const std::string& out_dir);

/// Writes `tasks_file`: one shell command a line, `ess-offline sweep MATRIX --out DIR --run ID`
/// with absolute paths, for GNU parallel (`parallel --joblog J --resume < tasks_file`, on
/// several machines with `--sshloginfile` over a shared directory); with `slurm_script`, also a
/// Slurm array-job script running line $SLURM_ARRAY_TASK_ID of it. Returns the number of tasks
/// (every run of the matrix; a finished run's task returns at once). The merge is mergeSweep.
std::size_t writeSweepTasks(const std::string& matrix_ini, const std::string& out_dir, const std::string& tasks_file,
                            const std::string& slurm_script = {});

/// This process's executable (/proc/self/exe), for the task lists.
std::string selfExecutable();

}  // namespace ess::pipeline
