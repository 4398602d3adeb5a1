#pragma once
// LiDAR sweeps paired with the LOCALIZATION_POSE of their own time. The localization publishes a
// sweep's pose after the sweep (it localizes that sweep), so a node that placed each sweep with
// the newest pose it had would place it with the previous sweep's pose: 0.1 m and 6 deg off at
// 1 m/s and 1 rad/s. Sweeps wait here until their pose comes; a sweep whose pose will not come (a
// newer pose is there, or too many wait) is dropped and counted.

#include <ess_msgs/lidar_scan_t.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <cstdlib>
#include <deque>
#include <optional>
#include <utility>

namespace ess::nodes {

class ScanPoseMatch {
 public:
  /// `tolerance_us`: a sweep and a pose this close in time belong together.
  explicit ScanPoseMatch(std::int64_t tolerance_us = 1000) : tol_(tolerance_us) {}
  void addPose(std::int64_t utime, const Eigen::Isometry3d& pose) {
    poses_.emplace_back(utime, pose);
    if (poses_.size() > 50) poses_.pop_front();
  }
  void addScan(const ess_msgs::lidar_scan_t& m) { scans_.push_back(m); }
  /// Calls place(scan, pose) for every sweep whose pose has come, in their order.
  template <class F>
  void drain(F&& place) {
    while (!scans_.empty()) {
      const auto& s = scans_.front();
      std::optional<Eigen::Isometry3d> hit;
      bool newer = false;
      for (const auto& [t, p] : poses_) {
        if (std::llabs(t - s.utime) <= tol_) hit = p;
        if (t > s.utime + tol_) newer = true;
      }
      if (hit) {
        place(s, *hit);
        scans_.pop_front();
        continue;
      }
      if (newer || scans_.size() > 5) {
        ++dropped_;
        scans_.pop_front();
        continue;
      }
      break;
    }
  }
  std::size_t dropped() const { return dropped_; }
  std::size_t waiting() const { return scans_.size(); }

 private:
  std::int64_t tol_;
  std::deque<ess_msgs::lidar_scan_t> scans_;
  std::deque<std::pair<std::int64_t, Eigen::Isometry3d>> poses_;
  std::size_t dropped_ = 0;
};

}  // namespace ess::nodes
