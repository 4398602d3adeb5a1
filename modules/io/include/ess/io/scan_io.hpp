#pragma once
// Scan files: a labelled point cloud in the world frame plus the sensor pose it was taken from.
// Binary PLY or PCD, chosen by the extension (.ply / .pcd). Plain data: no dependency on ess::sim.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace ess::io {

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
/// a missing file or an unknown extension an ess::IoError.
ScanData readScan(const std::string& path);

}  // namespace ess::io
