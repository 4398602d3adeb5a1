#pragma once
// toLcm() / fromLcm(): pure conversions between ess_msgs types and the plain types. fromLcm()
// validates and returns the reason of a rejection (wrong array length, NaN, a bad version)
// instead of throwing; toLcm() throws std::invalid_argument on input that cannot be encoded.

#include "ess/bridge/types.hpp"
#include "ess/io/scan_io.hpp"

#include <ess_msgs/image_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/velocity_cmd_t.hpp>
#include <ess_msgs/wheel_odom_t.hpp>

#include <optional>
#include <string>

namespace ess::bridge {

/// A value or the reason it was rejected.
template <typename T>
struct Result {
  std::optional<T> value;
  std::string error;  ///< empty when value is set
  explicit operator bool() const { return value.has_value(); }
  const T& operator*() const { return *value; }
  const T* operator->() const { return &*value; }
  static Result fail(std::string why) { return Result{std::nullopt, std::move(why)}; }
  static Result ok(T v) { return Result{std::move(v), {}}; }
};

ess_msgs::pose_cov_t toLcm(const PoseWithCov& p);
Result<PoseWithCov> fromLcm(const ess_msgs::pose_cov_t& m);

ess_msgs::wheel_odom_t toLcm(const WheelOdometry& o);
Result<WheelOdometry> fromLcm(const ess_msgs::wheel_odom_t& m);

ess_msgs::velocity_cmd_t toLcm(const VelocityCommand& c);
Result<VelocityCommand> fromLcm(const ess_msgs::velocity_cmd_t& m);

/// Ranges are rounded to `range_unit_m` (default 1 mm); a range beyond 65535 units, outside
/// [min, max] or non-finite is "no return" (0).
ess_msgs::lidar_scan_t toLcm(const RangeImage& r, float range_unit_m = 0.001f);
Result<RangeImage> fromLcm(const ess_msgs::lidar_scan_t& m);

/// compress_png: store the pixels PNG-compressed (lossless).
ess_msgs::image_t toLcm(const CameraImage& im, bool compress_png = false);
Result<CameraImage> fromLcm(const ess_msgs::image_t& m);

/// Pose helpers: position[3] + quaternion w x y z.
void poseToArrays(const Eigen::Isometry3d& pose, double position[3], double orientation[4]);
/// Rejects non-finite values and a quaternion whose norm is not 1 +- 1e-3 (it is normalised).
Result<Eigen::Isometry3d> poseFromArrays(const double position[3], const double orientation[4]);

/// The checksum of a scan's content (rows, cols, then each return: cell index, x y z, intensity;
/// little-endian bytes), FNV-1a 64-bit,
/// as "fnv1a64:<16 lowercase hex digits>". Identical for the data written and read back.
std::string scanChecksum(const io::Scan& scan);

/// The planar pose (x, y, yaw) of a 3D pose, and back (z = 0 unless given).
Eigen::Vector3d toPlanar(const Eigen::Isometry3d& pose);
Eigen::Isometry3d fromPlanar(double x_m, double y_m, double yaw_rad, double z_m = 0.0);

}  // namespace ess::bridge
