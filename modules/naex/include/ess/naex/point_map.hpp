#pragma once
// The Naex baseline's point map (thesis Sec. 4.1, Tab. 4.1/4.2: "the 2 cm LiDAR map"): every LiDAR
// point placed with the localization pose goes into a voxel grid of voxel_m; each voxel keeps one
// point, the centroid of the points that fell into it. An open-addressing hash table (linear
// probing, 24 bytes a voxel, kept at most half full): a full factory map holds tens of millions.

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace ess::naex {

class PointMap {
 public:
  /// `voxel_m` > 0 (throws std::invalid_argument).
  explicit PointMap(double voxel_m = 0.02);
  double voxel() const { return voxel_; }
  /// Adds world-frame points (a point farther than +-20 km from the origin is dropped).
  void add(const std::vector<Eigen::Vector3f>& points_world);
  void add(const Eigen::Vector3f& p);
  /// Voxels (= points of the map).
  std::size_t size() const { return size_; }
  /// Points added in all.
  std::size_t pointsAdded() const { return added_; }
  /// The centroids, ordered by voxel (deterministic for the same input).
  std::vector<Eigen::Vector3f> points() const;

 private:
  struct Slot {
    std::uint64_t key = 0;     ///< the voxel's key + 1 (0: empty)
    float sx = 0, sy = 0, sz = 0;  ///< sums of the points' offsets from the voxel's corner
    std::uint32_t n = 0;
  };
  void grow();
  double voxel_, inv_;
  std::vector<Slot> slots_;
  std::size_t size_ = 0, added_ = 0;
  int shift_ = 64;
};

}  // namespace ess::naex
