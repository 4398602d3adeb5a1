#pragma once
// LiDAR sweeps paired with the LOCALIZATION_POSE of their own time. The localization publishes a
// sweep's pose after the sweep, stamped with its newest odometry (often a tick after the sweep), so
// a node that placed each sweep with the newest pose it had would place it with the previous
// sweep's pose: 0.1 m and 6 deg off at 1 m/s and 1 rad/s. Sweeps wait here until a pose at or
// after their time has come, then are placed at the pose interpolated to their time (translation
// linear, rotation slerp) between two poses at most max_gap_us apart, or at the nearest pose when
// it is that close; a sweep with no such pose, or one of more than max_pending waiting, is dropped
// and counted. `Sweep` is any type with an `utime` (microseconds).

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdint>
#include <deque>
#include <optional>
#include <utility>

namespace ess::nodes {

/// The pose between two poses (translation linear, rotation slerp), f in [0, 1].
inline Eigen::Isometry3d posesBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double f) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::Quaterniond(a.rotation()).slerp(f, Eigen::Quaterniond(b.rotation())).toRotationMatrix();
  p.translation() = (1 - f) * a.translation() + f * b.translation();
  return p;
}

/// Stamped poses, kept for `keep_us`, looked up at any time.
class PoseHistory {
 public:
  explicit PoseHistory(std::int64_t max_gap_us = 300000, std::int64_t keep_us = 10'000'000) : gap_(max_gap_us), keep_(keep_us) {}
  /// False (ignored) when not newer than the last one.
  bool add(std::int64_t utime, const Eigen::Isometry3d& pose) {
    if (!poses_.empty() && utime <= poses_.back().first) return false;
    poses_.emplace_back(utime, pose);
    while (poses_.size() > 2 && poses_.front().first < utime - keep_) poses_.pop_front();
    return true;
  }
  /// The pose at `t`: interpolated between two poses at most max_gap_us apart, else the nearest
  /// one when it is within max_gap_us; else none.
  std::optional<Eigen::Isometry3d> at(std::int64_t t) const {
    if (poses_.empty()) return std::nullopt;
    const auto it = std::lower_bound(poses_.begin(), poses_.end(), t, [](const auto& p, std::int64_t u) { return p.first < u; });
    if (it != poses_.end() && it->first == t) return it->second;
    const bool after = it != poses_.end(), before = it != poses_.begin();
    if (after && before) {
      const auto& a = *(it - 1);
      const auto& b = *it;
      if (b.first - a.first <= gap_) return posesBetween(a.second, b.second, static_cast<double>(t - a.first) / static_cast<double>(b.first - a.first));
    }
    std::optional<Eigen::Isometry3d> best;
    std::int64_t bd = gap_ + 1;
    if (after && it->first - t < bd) {
      bd = it->first - t;
      best = it->second;
    }
    if (before && t - (it - 1)->first < bd) best = (it - 1)->second;
    return best;
  }
  bool empty() const { return poses_.empty(); }
  std::int64_t newest() const { return poses_.empty() ? INT64_MIN : poses_.back().first; }

 private:
  std::int64_t gap_, keep_;
  std::deque<std::pair<std::int64_t, Eigen::Isometry3d>> poses_;
};

template <class Sweep>
class ScanPoseMatch {
 public:
  explicit ScanPoseMatch(std::int64_t max_gap_us = 300000, int max_pending = 20) : poses_(max_gap_us), max_pending_(max_pending) {}
  /// False when the pose is not newer than the last one (ignored).
  bool addPose(std::int64_t utime, const Eigen::Isometry3d& pose) { return poses_.add(utime, pose); }
  void addScan(Sweep s) {
    scans_.push_back(std::move(s));
    while (static_cast<int>(scans_.size()) > max_pending_) {
      scans_.pop_front();
      ++dropped_;
    }
  }
  /// Calls place(sweep, pose) for every sweep whose pose has come, in their order.
  template <class F>
  void drain(F&& place) {
    while (!scans_.empty() && !poses_.empty() && poses_.newest() >= scans_.front().utime) {
      Sweep s = std::move(scans_.front());
      scans_.pop_front();
      const auto p = poses_.at(s.utime);
      if (!p) {
        ++dropped_;
        continue;
      }
      place(s, *p);
    }
  }
  const PoseHistory& poses() const { return poses_; }
  std::size_t dropped() const { return dropped_; }
  std::size_t waiting() const { return scans_.size(); }

 private:
  PoseHistory poses_;
  int max_pending_;
  std::deque<Sweep> scans_;
  std::size_t dropped_ = 0;
};

}  // namespace ess::nodes
