#pragma once
// sps.csv: the scanning positions of a run in one schema, written by ess-plan (the PK phase's
// ordered SPs) and ess-offline (the scans of a mission). A header row names the columns
//   index,phase,x_m,y_m,path_m,gain,decision_s,scan_file,part,selection_rank,cumulative_coverage,is_start,status,reason
// and readers find them by name, so columns may be added later. What does not apply to a row is
// empty (part: -1).

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace ess::io {

struct SpsRow {
  int index = 0;                      ///< 1-based order (ess-plan: path order; ess-offline: scan order)
  std::string phase;                  ///< pk, start, nbs, frontier, revisit
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  std::optional<double> path_m;       ///< cumulative path length when the scan starts (missions)
  std::optional<std::size_t> gain;    ///< predicted gain: NBS (eq. 3.6) or the PK SP's new elements
  std::optional<double> decision_s;   ///< duration of the decision that chose it (missions)
  std::string scan_file;              ///< the terrestrial scan, relative to the run directory
  int part = -1;                      ///< NBS model part (Sec. 3.4.7), -1 none
  std::optional<int> selection_rank;  ///< 1-based rank in the PK greedy selection (ess-plan)
  std::optional<double> cumulative_coverage;  ///< PK predicted coverage after it, path order (ess-plan)
  std::optional<bool> is_start;       ///< the PK candidate at the start (ess-plan)
  std::string status;                 ///< scanned | skipped (ess-planner)
  std::string reason;                 ///< why it was skipped, or a note (ess-planner)
};

/// The CSV text: the header row and one line per row.
std::string formatSpsCsv(const std::vector<SpsRow>& rows);
/// formatSpsCsv written atomically.
void writeSpsCsv(const std::string& path, const std::vector<SpsRow>& rows);
/// Reads a file with a header row: index, x_m and y_m are required, every other column is optional
/// (missing or empty: unset). ess::IoError when unreadable, ess::ParseError (file, line) when a
/// required column is missing or a value is malformed.
std::vector<SpsRow> readSpsCsv(const std::string& path);

}  // namespace ess::io
