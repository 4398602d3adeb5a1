#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// The scan files (issue #13): one simulated terrestrial scan of the default factory from its
/// start at 0.1 deg (and 0.05 deg, Tab. 4.6: 7200 x 3001), with the [scanner.terrestrial]
/// defaults (range noise and effects), written in today's format (organised PCD of ranges, DATA
/// binary, in the scanner frame + the truth file), in format 2 and in the earlier world-frame
/// binary PLY (the baseline), each read back from the page cache; all measured in this run, in
/// one process (single-threaded readers, best of 3). Keys scan_io.*:
/// bytes_per_scan_0p1deg (target 40 MB), bytes_per_scan_0p05deg (target 150 MB), the truth
/// files' bytes, read_s_0p1deg (readScan: the grid) and read_points_s_0p1deg (readScanPoints:
/// hall-frame points, what ess-check does), write_s_0p1deg, and the baseline's bytes and read
/// times (baseline_*; target: read at least as fast: read_speed_vs_baseline_0p1deg and
/// read_scan_speed_vs_baseline_0p1deg >= 1), each read's best wall time and (cpu_*) its best CPU
/// time (less sensitive to a shared machine).
Json benchScanIo(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
