#pragma once
#include "ess/common/json.hpp"
#include "ess/io/rawlog_io.hpp"
#include "ess/localization/localizer.hpp"

#include <string>
#include <vector>

namespace ess::bench {

/// MRPT's own ICP-SLAM application (/usr/bin/icp-slam, package mrpt-apps; CMetricMapBuilderICP,
/// classic 2D ICP on a planar point map, its demo's settings without the GUI) run on `records`
/// (2D scans and odometry, written as an observations-only rawlog) in `work_dir`. Its estimated
/// path has one pose per rawlog entry (log_estimated_path.txt), matched to the entries' times;
/// its time per scan is the mean of its own per-step times (log_times.txt, ms) of the laser
/// entries. The odometry is given without velocities (MRPT 2.5's extrapolation made NaN poses of them).
struct MrptIcpSlamRun {
  bool ran = false;
  std::string why;   ///< when it did not run
  int scans = 0;
  double ms_per_scan = 0, wall_s = 0;
  localization::TrajectoryErrors errors;
};
MrptIcpSlamRun runMrptIcpSlam(const std::vector<io::RawlogRecord>& records, const std::vector<localization::StampedPose>& truth,
                              const std::string& work_dir);

/// The ICP-SLAM baseline beside ours on one simulated drive (the cell world's ess-trial drive with
/// the OS0 of params/deploy/nodes.ini): ours on the 3D scans (SlamCore, one core), MRPT's
/// icp-slam on the same drive exported as 2D scans (ess-slam export-rawlog --2d: per azimuth the
/// nearest return 0.2-2 m above the floor). Keys slam_cell.mrpt_icp_slam.*.
Json benchSlamMrpt(const std::string& source_dir, const std::string& scratch_dir);

/// MRPT's icp-slam on the `slam` benchmark's factory drive (slam_drive.hpp: the same path,
/// odometry and OS0-128 scans as `slam`, made 2D): keys slam.mrpt_icp_slam.* beside slam.*
/// when run together (`ess-bench --only slam,slam_mrpt_factory`).
Json benchSlamMrptFactory(const std::string& source_dir, const std::string& scratch_dir);

}  // namespace ess::bench
