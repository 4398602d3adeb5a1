#pragma once
// The OS0-like LiDAR rendered from a pose: Embree ray tracing of the world mesh into a range
// image (RangeImage). Pure computation.

#include "ess/sensors/sources.hpp"
#include "ess/common/rng.hpp"
#include "ess/sim/scan_sim.hpp"

#include <vector>

namespace ess::sensors {

class EmbreeLidar : public LidarSource {
 public:
  /// `spec`: a full-circle LiDAR (h_fov 360), e.g. sim::ScanSpec::os0_128(); `noise`: add the
  /// spec's range noise (seeded). spec.floor_mirror_fraction > 0: a polished floor (rays that hit
  /// the floor at z = 0 go on mirrored with that probability, from a second seeded stream).
  EmbreeLidar(const sim::MeshScene& scene, sim::ScanSpec spec, bool noise, std::uint64_t seed);
  int rows() const override { return rows_; }
  int cols() const override { return cols_; }
  const std::vector<float>& elevations() const { return elev_; }
  /// Renders into `out` (buffers reused).
  void render(const Eigen::Isometry3d& sensor_pose_world, RangeImage& out) override;

 private:
  const sim::MeshScene& scene_;
  sim::ScanSpec spec_;
  bool noise_;
  Rng rng_;
  Rng mirror_rng_;
  int rows_ = 0, cols_ = 0;
  std::vector<Eigen::Vector3f> dirs_;
  std::vector<float> elev_;
  std::vector<double> range_;

 public:
  /// Mirror returns produced by the last render() (a polished floor), for tests.
  std::size_t lastMirrorReturns() const { return last_mirror_; }

 private:
  std::size_t last_mirror_ = 0;
};

}  // namespace ess::sensors
