#pragma once
// The world-frame scan files of ESS before issue #13 (a labelled point cloud in the world frame at
// the exact simulated pose, binary PLY or PCD). Kept only as the baseline of the scan-IO benchmark
// and to recognise such a file: every tool reads and writes scans with ess/io/scan_io.hpp (the
// scanner-frame organised grid, docs/scan-format.md) and refuses these with a message.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "ess/io/scan_io.hpp"

namespace ess::io::legacy {

/// The scanner-frame writer of format 2 (ESS before the range layout: an organised
/// binary_compressed PCD of float x y z and uint8 intensity, about 13 bytes a return), kept for
/// the scan-IO benchmark's baseline and the tests that prove such files are still read
/// (readScan reads both formats). Same checks as writeScan except the layout (optional here).
void writeScanFormat2(const std::string& path, const Scan& scan);

struct ScanData {
  std::vector<Eigen::Vector3f> points_world;  ///< metres, world frame
  std::vector<std::int32_t> labels;           ///< object id per point (-1: hall shell)
  Eigen::Isometry3d sensor_pose_world{Eigen::Isometry3d::Identity()};  ///< sensor -> world
  std::map<std::string, std::string> meta;    ///< free key/value pairs (sensor, seed, ...)
};

/// Writes a scan atomically (temporary file, fsync, rename).
///  .ply: binary_little_endian, vertex properties float x y z, int object_id; header comments
///        "comment sensor_pose x y z qx qy qz qw", "comment points N", "comment meta KEY VALUE".
///  .pcd: v0.7, FIELDS x y z label (F F F I), DATA binary, VIEWPOINT x y z qw qx qy qz (the pose),
///        header comments "# meta KEY VALUE".
/// Meta keys must be non-empty words (no white space), values one line. Throws
/// std::invalid_argument (sizes differ, a bad meta entry, a non-finite pose), ess::IoError (an
/// unknown extension, a write failure).
void writeScan(const std::string& path, const std::vector<Eigen::Vector3f>& points_world,
               const std::vector<std::int32_t>& labels, const Eigen::Isometry3d& sensor_pose_world,
               const std::map<std::string, std::string>& meta = {});
void writeScan(const std::string& path, const ScanData& scan);

/// Reads a scan written by writeScan (binary PLY / binary PCD; other scalar vertex properties or
/// PCD fields are skipped, labels read from object_id or label). The pose is required (PLY
/// comment sensor_pose, PCD VIEWPOINT). Every malformed file (bad header, missing pose, a point
/// count that disagrees, truncated data, non-finite points) is an ess::ParseError naming the file;
/// a missing file or an unknown extension an ess::IoError. The file is read in blocks of about 1 MB
/// straight into the decoder and decoded record by record with memcpy (about 0.2 s for an 86 MB,
/// 5.4-million-point scan in the page cache, most of it first-touching the output's memory).
ScanData readScan(const std::string& path);

/// The points of a scan file without its labels or meta (what a consumer that must not see the
/// simulator's truth, such as the installation check, needs).
struct ScanPoints {
  std::vector<Eigen::Vector3f> points;  ///< metres, world frame: all points, or those `keep` accepted
  std::size_t points_in_file = 0;       ///< the scan's point count (before `keep`)
  Eigen::Isometry3d sensor_pose_world{Eigen::Isometry3d::Identity()};  ///< sensor -> world
};

/// Reads a scan like readScan, with the same validation and the same errors (every point is still
/// checked for being finite, the pose is still required), but never decodes the labels. With
/// `keep`, only the points it accepts are returned, tested as they are decoded, so a filtering
/// reader never holds the whole scan; `keep` is called from the calling thread, in file order.
ScanPoints readScanPoints(const std::string& path, const std::function<bool(const Eigen::Vector3f&)>& keep = {});

}  // namespace ess::io::legacy
