#pragma once
// Plain data at the seams between the processes and the algorithm modules (no LCM types).

#include "ess/sensors/images.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::bridge {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// A 3D pose (child -> frame) with a covariance over x y z roll pitch yaw (m, rad).
struct PoseWithCov {
  std::int64_t utime = 0;  ///< simulated clock, microseconds
  std::string frame = "world";
  std::string child_frame = "base_link";
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  Matrix6d covariance{Matrix6d::Zero()};
};

/// Planar wheel odometry of a differential-drive base.
struct WheelOdometry {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;  ///< odometry frame (dead reckoning, drifts)
  double v_mps = 0.0, w_radps = 0.0;           ///< measured velocities
  double left_m = 0.0, right_m = 0.0;          ///< cumulative wheel travel
  Eigen::Matrix3d covariance{Eigen::Matrix3d::Zero()};
};

/// A velocity command.
struct VelocityCommand {
  std::int64_t utime = 0;
  std::string source = "test";
  double v_mps = 0.0;
  double w_radps = 0.0;
  std::int64_t timeout_us = 0;  ///< 0: the base's default
};

// The sensors' outputs (ess::sensors), under their bridge names.
using sensors::CameraImage;
using sensors::RangeImage;

}  // namespace ess::bridge
