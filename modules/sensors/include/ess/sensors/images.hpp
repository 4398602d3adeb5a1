#pragma once
// What the sensors produce: a LiDAR range image and a pinhole camera image. Plain data (no LCM
// types); ess::bridge converts them to and from the messages.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::sensors {

/// A LiDAR sweep as a range image: row r at elevation_rad[r] (up positive), column c at azimuth
/// azimuth0_rad + c * 2 pi / cols; range_m row-major, 0 or non-finite = no return.
struct RangeImage {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  std::string sensor = "os0_128";
  Eigen::Isometry3d sensor_pose_world{Eigen::Isometry3d::Identity()};
  float min_range_m = 0.3f, max_range_m = 50.0f;
  float azimuth0_rad = 0.0f;
  int rows = 0, cols = 0;
  std::vector<float> elevation_rad;  ///< rows entries
  std::vector<float> range_m;        ///< rows * cols entries

  /// The direction of (r, c) in the sensor frame (unit).
  Eigen::Vector3f direction(int r, int c) const;
  /// Every return as a world-frame point, row-major order.
  std::vector<Eigen::Vector3f> pointsWorld() const;
};

/// A pinhole camera image. Camera frame: x right, y down, z forward.
struct CameraImage {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  std::string camera = "front";
  int width = 0, height = 0;
  int channels = 1;                     ///< 1: mono8, 3: rgb8
  std::vector<std::uint8_t> pixels;     ///< rows without padding
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Isometry3d camera_pose_world{Eigen::Isometry3d::Identity()};
};

}  // namespace ess::sensors
