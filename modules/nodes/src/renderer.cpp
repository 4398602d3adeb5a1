#include "ess/nodes/renderer.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"

#include <algorithm>

namespace ess::nodes {

RendererNode::RendererNode(Bus& bus, RendererConfig cfg, sensors::LidarSource& lidar, sensors::CameraSource* camera,
                           MapHook map)
    : bus_(bus), cfg_(std::move(cfg)), lidar_(lidar), camera_(camera), map_(std::move(map)),
      time_(bus, [this](std::int64_t u, std::int64_t s) { onTick(u, s); }), pose_gate_(cfg_.workspace) {
  bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kGroundTruthPose, [this](const ess_msgs::pose_cov_t& m) {
    const auto pose = bridge::fromLcm(m)->pose;
    if (pose_gate_.accept(bus_.process(), msgs::kGroundTruthPose, pose)) {
      pose_ = pose;
      pose_utime_ = m.utime;
    }
  });
}

void RendererNode::onTick(std::int64_t utime, std::int64_t) {
  if (before_tick_) before_tick_(utime);
  if (!pose_) return;
  // A sensor's time is when the scene was seen: the time of the pose it is rendered at. In
  // lockstep the husky's pose of this tick can arrive after the tick itself; stamping the scan
  // with the tick's time would put it one tick (5 cm at 1 m/s with 50 ms ticks) off its pose.
  const std::int64_t seen = std::min(utime, pose_utime_);
  if (next_lidar_ < 0) next_lidar_ = next_cam_ = next_map_ = utime;
  if (cfg_.lidar_period_us > 0 && utime >= next_lidar_) {
    next_lidar_ += cfg_.lidar_period_us * ((utime - next_lidar_) / cfg_.lidar_period_us + 1);
    lidar_.render(*pose_ * Eigen::Translation3d(0, 0, cfg_.lidar_height_m), image_);
    image_.utime = seen;
    image_.seq = static_cast<std::int64_t>(scans_);
    if (bus_.publish(msgs::kLidarScan, bridge::toLcm(image_, cfg_.range_unit_m))) ++scans_;
  }
  if (camera_ && cfg_.camera_period_us > 0 && utime >= next_cam_) {
    next_cam_ += cfg_.camera_period_us * ((utime - next_cam_) / cfg_.camera_period_us + 1);
    auto im = camera_->render(*pose_ * cfg_.camera_in_base);
    im.utime = seen;
    im.seq = static_cast<std::int64_t>(images_);
    if (bus_.publish(msgs::kCameraImage, bridge::toLcm(im, cfg_.camera_png))) ++images_;
  }
  if (map_ && cfg_.map_period_us > 0 && utime >= next_map_) {
    next_map_ += cfg_.map_period_us * ((utime - next_map_) / cfg_.map_period_us + 1);
    // The picture is a by-product: a failed write (disk full) is logged, the sensors go on.
    try {
      map_(seen, *pose_);
      map_failures_.end(bus_.process(), "map picture failures");
    } catch (const std::exception& e) {
      map_failures_.hit(bus_.process(), std::string("the map picture was not written (going on): ") + e.what());
    }
  }
}

}  // namespace ess::nodes
