#pragma once
// Off-screen rendering of the world with MRPT's CFBORender over EGL (Mesa's software device
// without a GPU): a pinhole camera that sees the AprilTag markers, and a depth-rendering LiDAR
// (depth sub-views sampled at the beam pattern, as MVSim does). MRPT types stay in the sources.

#include "ess/sensors/sources.hpp"
#include "ess/render/markers.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/scene.hpp"

#include <memory>
#include <vector>

namespace ess::render {

struct CameraConfig {
  int width = 640, height = 480;   ///< pixels
  double hfov_deg = 60.0;          ///< horizontal field of view (fx = fy from it)
  Eigen::Isometry3d camera_in_base{Eigen::Isometry3d::Identity()};  ///< camera (x right, y down, z forward) -> base
  bool gray = false;               ///< mono8 instead of rgb8
  int supersample = 2;             ///< render at this multiple and average down (anti-aliasing)
  double fx() const;
  double cx() const { return 0.5 * width; }
  double cy() const { return 0.5 * height; }
};

/// The camera -> base rotation of a camera looking along the base's +x, pitched down by `pitch`.
Eigen::Isometry3d forwardCamera(double x_m, double y_m, double z_m, double pitch_deg);

/// The GL scene of a world (mesh coloured by label) plus the markers as textured squares.
class GlWorld {
 public:
  GlWorld(const world::Scene& scene, const std::vector<Marker>& markers);
  ~GlWorld();
  GlWorld(const GlWorld&) = delete;
  GlWorld& operator=(const GlWorld&) = delete;
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// A pinhole camera rendering the GL world.
class FboCamera : public sensors::CameraSource {
 public:
  FboCamera(const world::Scene& scene, const std::vector<Marker>& markers, const CameraConfig& cfg);
  ~FboCamera() override;
  sensors::CameraImage render(const Eigen::Isometry3d& camera_pose_world) override;
  /// Also the depth (metres along +z, 0 = nothing), row-major.
  sensors::CameraImage render(const Eigen::Isometry3d& camera_pose_world, std::vector<float>* depth);
  const CameraConfig& config() const { return cfg_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  CameraConfig cfg_;
};

/// The LiDAR by depth rendering: `views` sub-views around the vertical axis, each a pinhole
/// depth image, sampled at every beam (inverse depth interpolated bilinearly: exact on planes).
/// The depth buffer read back through MRPT on Mesa loses precision with range (~1e-4 * z^2 /
/// near): each view is rendered twice, with a near and a far clip plane, and the near pass wins
/// where it sees something.
class EglDepthLidar : public sensors::LidarSource {
 public:
  EglDepthLidar(const world::Scene& scene, sim::ScanSpec spec, int views = 6, int view_width_px = 512);
  ~EglDepthLidar() override;
  int rows() const override { return rows_; }
  int cols() const override { return cols_; }
  void render(const Eigen::Isometry3d& sensor_pose_world, sensors::RangeImage& out) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  sim::ScanSpec spec_;
  int rows_ = 0, cols_ = 0;
};

}  // namespace ess::render
