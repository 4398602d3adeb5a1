#pragma once
// The sensor interfaces the renderer process drives: a LiDAR and a camera rendering from a pose.
// Implementations: sensors::EmbreeLidar (ray tracing), render::EglDepthLidar and render::FboCamera
// (off-screen GL), fakes in tests.

#include "ess/sensors/images.hpp"

#include <Eigen/Geometry>

namespace ess::sensors {

/// A LiDAR producing range images from a pose.
class LidarSource {
 public:
  virtual ~LidarSource() = default;
  virtual void render(const Eigen::Isometry3d& sensor_pose_world, RangeImage& out) = 0;
  virtual int rows() const = 0;
  virtual int cols() const = 0;
};

/// A camera producing images from a pose (the CFBORender camera, or a fake in tests).
class CameraSource {
 public:
  virtual ~CameraSource() = default;
  /// The image seen from the camera at `camera_pose_world` (x right, y down, z forward).
  virtual CameraImage render(const Eigen::Isometry3d& camera_pose_world) = 0;
};

}  // namespace ess::sensors
