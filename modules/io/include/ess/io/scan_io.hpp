#pragma once
// Terrestrial scans as the scanner delivers them (issue #13, docs/scan-format.md): an organised
// grid (rows = polar angle from the zenith, columns = azimuth) of RANGES in the scanner's frame,
// NaN where the beam gave no return, an 8-bit intensity, the grid's angular layout, and the
// scanner's pose in the hall as it is KNOWN (estimated by the robot, registered, or - flagged -
// the ground truth). Stored as an organised PCD v0.7 (`ess scan 3`) that PCL reads: WIDTH =
// columns, HEIGHT = rows, FIELDS range intensity (F 4, U 1: 5 bytes a cell), DATA binary,
// VIEWPOINT = the pose, the layout in a `# ess grid` comment. In memory a Scan still holds the
// points (range x the cell's direction) in the scanner frame. The files of format 2 (x y z
// intensity, binary_compressed) are still read. The simulator's ground truth (the true pose, the
// per-point object labels) goes to a separate truth file (.truth) that only evaluation reads.
// Plain data: no dependency on ess::sim.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace ess::io {

/// What the pose stored with a scan is.
enum class PoseKind {
  Estimated,    ///< the robot's estimate (localization, SLAM, or ess-offline's pose-error model)
  GroundTruth,  ///< the simulator's exact pose (ess-leica until localization publishes one): flagged
  Registered,   ///< refined by scan registration (ess-register)
};
/// "estimated", "ground_truth", "registered".
const char* toString(PoseKind k);
/// The inverse of toString; false for another word.
bool poseKindFrom(const std::string& word, PoseKind& out);

/// std::allocator, except that value-initialising an element (vector::resize(n)) leaves a
/// trivial one uninitialised: a reader that writes every element skips the memset (tens of MB a
/// scan). resize(n, value), assign() and the constructors with a value fill as usual.
template <class T>
struct UninitAllocator : std::allocator<T> {
  using std::allocator<T>::allocator;
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible<U>::value) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
using ScanFloats = std::vector<float, UninitAllocator<float>>;
using ScanBytes = std::vector<std::uint8_t, UninitAllocator<std::uint8_t>>;

/// The angular layout of a scan's grid: the direction of cell (row r, column c) is polar angle
/// phi = polar0 + r * polar_step from +z (the zenith) and azimuth theta = azimuth0 + c *
/// azimuth_step about +z: x = sin phi cos theta, y = sin phi sin theta, z = cos phi (the order of
/// raycast::directionSet).
struct ScanGridLayout {
  double azimuth0_deg = 0.0, azimuth_step_deg = 0.0;
  double polar0_deg = 0.0, polar_step_deg = 0.0;
  /// Both steps positive and every number finite.
  bool valid() const;
};

/// A scan: rows x columns, row-major (column fastest), in the scanner's frame.
struct Scan {
  std::size_t rows = 0, cols = 0;
  /// The grid's directions; writeScan needs it (a format-2 file read back has none: invalid).
  ScanGridLayout layout;
  std::vector<Eigen::Vector3f> points;    ///< rows * cols, metres, scanner frame; NaN x y z: no return
  ScanBytes intensity;                    ///< rows * cols (0 where no return)
  /// rows * cols ranges (NaN: no return) as the file holds them, or empty. readScan and
  /// snapToStored fill it; writeScan stores it as it is when every point is still its range x its
  /// cell's direction (else it stores the points' ranges), so a scan read and written again, or
  /// snapped and written, keeps its bits.
  ScanFloats range;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};  ///< scanner -> hall, as known (see pose_kind)
  PoseKind pose_kind = PoseKind::Estimated;
  std::map<std::string, std::string> meta;  ///< free key/value pairs (sensor, h_res_deg, v_res_deg, ...)

  bool hasReturn(std::size_t i) const { return points[i].allFinite(); }
  /// Cells with a return.
  std::size_t returns() const;
};

/// The most cells a scan's grid may have: 2^28, five times the finest BLK360 grid (about 10 600 x
/// 5 300 at 0.034 degrees). The readers refuse a larger grid before allocating it.
inline constexpr std::uint64_t kMaxScanCells = std::uint64_t{1} << 28;

/// The simulator's truth about one scan (evaluation only: no estimate, decision or pose may read it).
struct ScanTruth {
  std::size_t rows = 0, cols = 0;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};  ///< the exact scanner -> world pose
  std::vector<std::int32_t> labels;  ///< rows * cols: object id of the return (-1 hall shell, kNoReturnLabel none)
};
inline constexpr std::int32_t kNoReturnLabel = -2;

/// The scan's truth file beside it: scans/scan_03.pcd -> scans/scan_03.truth.
std::string truthPathOf(const std::string& scan_path);

/// Writes a scan atomically (temporary file, fsync, rename) as an organised PCD of range and
/// intensity, DATA binary (the path must end in .pcd). Each point is stored as its range along
/// its cell's direction. Throws std::invalid_argument (a grid whose sizes disagree, an empty
/// grid, no valid layout, a point further than max(steps) off its cell's direction, a non-finite
/// or non-rigid pose, a bad meta entry: key a word, value one line), ess::IoError (another
/// extension, a write failure).
void writeScan(const std::string& path, const Scan& scan);

/// What writeScan stores and readScan gives back: each return replaced by (float) range x its
/// cell's direction, as readScan computes it (the simulator and --resume use it so that a scan in
/// memory equals the one read back). Needs a valid layout (std::invalid_argument otherwise).
void snapToStored(Scan& scan);

/// Reads a scan written by writeScan (format 3: range intensity, DATA binary) or by the ESS of
/// format 2 (float x y z, an optional 8-bit intensity; DATA binary or binary_compressed; its
/// layout is left invalid). Every malformed
/// file is an ess::ParseError naming the file: a bad header or grid (WIDTH x HEIGHT != POINTS,
/// x y z or range not F 4, a missing or bad `# ess grid` layout, a negative or infinite range,
/// compressed data that does not decode to the stated size, truncated data, an
/// infinite coordinate), a missing or non-finite VIEWPOINT, a VIEWPOINT quaternion that is not
/// unit (not a rotation), a missing or unknown pose kind, a world-frame scan of an earlier ESS
/// (.ply, or a PCD without the grid: refused with a message saying so), a scan with no return. A
/// missing file or an unknown extension is an ess::IoError.
Scan readScan(const std::string& path);

/// The header of a scan file (grid size, pose, kind, meta) without its data; the same checks of
/// the header as readScan.
struct ScanHeader {
  std::size_t rows = 0, cols = 0;
  int format = 3;         ///< 3: range intensity; 2: x y z intensity (read only)
  ScanGridLayout layout;  ///< format 3; invalid for format 2
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  PoseKind pose_kind = PoseKind::Estimated;
  std::map<std::string, std::string> meta;
};
ScanHeader readScanHeader(const std::string& path);

/// The returns of a scan in the hall frame, for a consumer that needs world points only (the
/// installation check): each return transformed by `pose` (scanner -> hall: the registered one)
/// or, when `pose` is null, by the file's own pose. With `keep`, only the points it accepts are
/// returned (tested in the hall frame as they are decoded, from the calling thread, in grid order).
/// Format 3: the point of cell (r, c) with range d is computed in float from rotated direction
/// tables, d (sin(phi_r) A_c + B_r) + t with A_c = cos(theta_c) R e_x + sin(theta_c) R e_y and
/// B_r = cos(phi_r) R e_z (each rounded from double): R (d u_rc) + t within float rounding, and at
/// the identity pose exactly the grid's point (what readScan gives). Format 2: (pose *
/// p.cast<double>()).cast<float>(). Single-threaded, the data streamed through a small buffer.
struct ScanPoints {
  std::vector<Eigen::Vector3f> points;  ///< metres, hall frame
  std::size_t points_in_file = 0;       ///< the scan's returns (before `keep`)
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};  ///< the pose applied (scanner -> hall)
  ScanHeader header;                    ///< as in the file
};
ScanPoints readScanPoints(const std::string& path, const std::function<bool(const Eigen::Vector3f&)>& keep = {},
                          const Eigen::Isometry3d* pose = nullptr);

/// The hall-frame returns of `scan` at `pose` (scanner -> hall), in grid order, bit for bit what
/// readScanPoints returns of the file the scan was read from: from its ranges as readScanPoints
/// computes a format-3 file when the scan carries them (a valid layout, `range` filled and every
/// point still its range along its cell: read from format 3 or snapped), else each point as
/// (pose * p.cast<double>()).cast<float>() (format 2).
std::vector<Eigen::Vector3f> worldPoints(const Scan& scan, const Eigen::Isometry3d& pose);

/// Writes the returns of the scan file `scan_path` in the hall frame at `pose` (null: the file's
/// own pose) as a binary little-endian PLY with float x y z and uchar intensity, for viewers
/// (CloudCompare, MeshLab, pcl_ply2pcd); atomically. Returns the points written.
std::size_t exportScanPly(const std::string& scan_path, const std::string& ply_path, const Eigen::Isometry3d* pose = nullptr);

/// Writes a truth file atomically: "ESSTRUTH" magic, version, rows, cols, the pose (tx ty tz qw qx
/// qy qz, float64) and the labels run-length encoded (int32 label, uint32 run), little-endian.
/// Throws std::invalid_argument (sizes disagree, a non-rigid pose), ess::IoError.
void writeScanTruth(const std::string& path, const ScanTruth& truth);
/// Reads a truth file; ess::ParseError naming the file when it is malformed (a grid beyond
/// kMaxScanCells, label runs that do not cover it exactly, ...).
ScanTruth readScanTruth(const std::string& path);

/// Checks that `pose` is finite and a rotation (R^T R = I within 1e-6, det +1): the message
/// names what is wrong, empty when it is fine.
std::string poseProblem(const Eigen::Isometry3d& pose);

}  // namespace ess::io

namespace ess::io {

/// One row of a registration's poses file (<mission>/registration/poses.csv, written by
/// ess-register): CSV (ess/io/csv.hpp) with the header `scan,status,x_m,y_m,z_m,qw,qx,qy,qz`;
/// scan = the scan file's name (scan_03.pcd), status = registered | failed, the pose scanner ->
/// hall (a failed row's pose fields may be empty).
struct ScanPoseRow {
  std::string scan;
  bool registered = false;
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  int line = 0;  ///< where it was read (0: not read from a file)
};
/// Reads a poses file; every problem is an ess::ParseError naming the file and line: a missing or
/// different header, a short row, an unknown status, a number that does not parse, a registered
/// pose that is NaN or whose quaternion is not unit (not a rotation), a scan named twice.
std::vector<ScanPoseRow> readScanPoses(const std::string& path);
/// Writes a poses file atomically (%.17g numbers); throws std::invalid_argument for a registered
/// row whose pose is not a finite rotation.
void writeScanPoses(const std::string& path, const std::vector<ScanPoseRow>& rows);
/// The header line's fields.
const std::vector<std::string>& scanPosesHeader();

}  // namespace ess::io
