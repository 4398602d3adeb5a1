#pragma once
// ess-renderer's node: from GROUND_TRUTH_POSE it publishes LIDAR_SCAN every lidar_period_us of
// simulated time (Embree range image), CAMERA_IMAGE every camera_period_us (when a camera is
// given), and calls the map-picture hook every map_period_us (an exception of the hook, e.g. a
// full disk, is logged and counted: the sensors go on).

#include "ess/nodes/bus.hpp"
#include "ess/nodes/pose_gate.hpp"
#include "ess/sensors/sources.hpp"

#include <functional>
#include <optional>

namespace ess::nodes {

struct RendererConfig {
  std::int64_t lidar_period_us = 100000;   ///< 10 Hz
  double lidar_height_m = 0.8;             ///< LiDAR origin above the base's floor point
  std::int64_t camera_period_us = 0;       ///< 0: no camera
  Eigen::Isometry3d camera_in_base{Eigen::Isometry3d::Identity()};  ///< camera -> base_link
  bool camera_png = false;                 ///< PNG-compress the images
  std::int64_t map_period_us = 0;          ///< 0: no picture
  float range_unit_m = 0.001f;
  /// Where the base can be (hallWorkspace()); a pose outside is not used. Unset: anywhere.
  std::optional<Eigen::AlignedBox3d> workspace;
};

class RendererNode {
 public:
  using MapHook = std::function<void(std::int64_t utime, const Eigen::Isometry3d& base_pose)>;
  RendererNode(Bus& bus, RendererConfig cfg, sensors::LidarSource& lidar, sensors::CameraSource* camera = nullptr, MapHook map = {});
  std::size_t scans() const { return scans_; }
  std::size_t images() const { return images_; }
  std::size_t mapFailures() const { return map_failures_.total(); }
  /// Poses from the bus not used (outside the workspace).
  std::size_t posesRejected() const { return pose_gate_.rejected(); }
  /// Called with each tick's simulated time before anything is rendered (the world's faults).
  void onEveryTick(std::function<void(std::int64_t utime)> f) { before_tick_ = std::move(f); }

 private:
  void onTick(std::int64_t utime, std::int64_t step_us);

  Bus& bus_;
  RendererConfig cfg_;
  sensors::LidarSource& lidar_;
  sensors::CameraSource* camera_;
  MapHook map_;
  std::function<void(std::int64_t)> before_tick_;
  SimTime time_;
  PoseGate pose_gate_;
  std::optional<Eigen::Isometry3d> pose_;
  std::int64_t pose_utime_ = 0;  // the GROUND_TRUTH_POSE's time: the sensors' time stamps
  std::int64_t next_lidar_ = -1, next_cam_ = -1, next_map_ = -1;
  std::size_t scans_ = 0, images_ = 0;
  Burst map_failures_;
  sensors::RangeImage image_;
};

}  // namespace ess::nodes
