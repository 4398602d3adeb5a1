#pragma once
// MRPT rawlogs (the format of MRPT's own datasets and of RawLogViewer): reading the lasers and the
// odometry of either layout (actions/sensory frames or observations only) into plain records, and
// writing such records as an observations-only rawlog. Bad input: a file that is not a rawlog, is
// truncated or has no laser is an ess::IoError naming the file; a record with NaN or a timestamp
// that goes back or repeats is left out, counted and described in the report.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::io {

/// One laser observation. Planar scans keep their rays (exact); 3D ones their points.
struct RawlogLaser {
  std::int64_t utime = 0;          ///< microseconds (MRPT timestamp, Unix epoch)
  std::string type;                ///< the MRPT class: CObservation2DRangeScan, CObservation3DRangeScan, ...
  std::string label;               ///< sensorLabel
  Eigen::Isometry3d sensor_in_base{Eigen::Isometry3d::Identity()};  ///< sensorPose
  bool planar = false;
  // planar: ray i at angle0_rad + i * increment_rad (counter-clockwise, sensor frame), 0 = no return
  double angle0_rad = 0.0, increment_rad = 0.0;
  float max_range_m = 0.0f;
  std::vector<float> ranges_m;
  // 3D (also filled for planar): the returns in the sensor frame
  std::vector<Eigen::Vector3f> points_sensor;
};

/// The wheel odometry at a time: the dead-reckoned planar pose of the odometry frame.
struct RawlogOdometry {
  std::int64_t utime = 0;
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  bool has_velocity = false;
  double v_mps = 0.0, w_radps = 0.0;
};

struct RawlogRecord {
  enum class Kind { Laser, Odometry } kind = Kind::Laser;
  RawlogLaser laser;
  RawlogOdometry odometry;
  std::int64_t utime() const { return kind == Kind::Laser ? laser.utime : odometry.utime; }
};

/// What reading found and left out.
struct RawlogReport {
  std::string file;
  long entries = 0;                 ///< serialized objects read
  long lasers = 0, odometry = 0;    ///< records returned
  long other = 0;                   ///< observations of other kinds (images, GPS, ...), skipped
  long rejected_nan = 0, rejected_out_of_order = 0, rejected_repeated = 0, rejected_empty = 0;
  long nan_points = 0;              ///< non-finite ranges or points dropped inside kept scans
  std::vector<std::string> types;   ///< every class met, once each
  std::vector<std::string> messages;  ///< the first rejections, each "FILE: entry N: why"
  long rejected() const { return rejected_nan + rejected_out_of_order + rejected_repeated + rejected_empty; }
};

/// Reads `path` (gzip-compressed or not). Throws ess::IoError naming the file when it cannot be
/// opened or parsed, is truncated, or holds no laser observation.
std::vector<RawlogRecord> readRawlog(const std::string& path, RawlogReport* report = nullptr);

/// Writes an observations-only rawlog (gzip): planar lasers as CObservation2DRangeScan, 3D ones
/// as CObservationPointCloud, odometry as CObservationOdometry; `label` names the sensors.
/// Atomic (a temporary beside `path`, renamed). Times are written as utime + `time_offset_us`
/// (MRPT takes the time 0 for "no timestamp": a simulated clock that starts at 0 needs an offset).
void writeRawlog(const std::string& path, const std::vector<RawlogRecord>& records, std::int64_t time_offset_us = 0);

/// The offset that writeRawlog needs for `records`: 0 when they carry wall-clock times, else
/// kSimEpochUs (2026-01-01T00:00:00Z) so that the simulated time 0 is a valid MRPT timestamp.
inline constexpr std::int64_t kSimEpochUs = 1767225600LL * 1000000LL;
std::int64_t rawlogTimeOffset(const std::vector<RawlogRecord>& records);

}  // namespace ess::io
