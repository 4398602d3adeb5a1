#pragma once
// ess-leica's node: the terrestrial-scanner trigger (thesis Sec. 2.3, 3.5.2, 5.1). On
// SCAN_REQUEST it accepts (or refuses with a reason on SCAN_FAILED: busy, moving, no pose, a bad
// name), reports progress on SCAN_PROGRESS as the head turns through its sectors over the
// configured duration of simulated time, then acquires the scan at the pose where the scanner
// stands, writes it atomically (temporary file, fsync, rename) in the scanner frame with the pose
// it was given - the robot's estimate of LOCALIZATION_POSE (pose_kind estimated; [leica]
// pose_source = ground_truth takes GROUND_TRUTH_POSE instead, for simulator tests, flagged
// pose_kind ground_truth) - and its checksum, the simulator's truth beside it (.truth), and only
// then publishes SCAN_DONE. The simulation backend takes the scan where the scanner truly stands
// (SimTruthPose: the simulator's side); the node itself never reads the ground truth unless
// pose_source says so. Moving during the scan fails it; so does an empty scan. A base
// pose outside the backend's workspace (the hall) is not used.

#include "ess/io/scan_io.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/pose_gate.hpp"
#include "ess/sim/scan_sim.hpp"

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>

namespace ess::nodes {

/// A scan as acquired: the grid in the scanner frame (its pose set by the node) and, from a
/// simulation, its truth (rows 0: none, as from a real scanner).
struct AcquiredScan {
  io::Scan scan;
  io::ScanTruth truth;
};

/// A simulated scan as files hold it: the grid in the scanner frame (meta sensor, h_res_deg,
/// v_res_deg, rays; pose and kind left to the caller) and its truth at `sim.sensor_pose_world`.
AcquiredScan toAcquiredScan(const sim::SimulatedScan& sim, const sim::ScanSpec& spec);

/// Where the points come from: the simulation here, the BLK360's SDK on the robot.
class ScanBackend {
 public:
  virtual ~ScanBackend() = default;
  /// The scan from `sensor_pose_world` (the scanner's own frame: the pose is only where to
  /// simulate it). Throws on failure.
  virtual AcquiredScan acquire(const Eigen::Isometry3d& sensor_pose_world, std::uint64_t seed) = 0;
  virtual std::string name() const = 0;
  /// Where the scanner can stand (the hall); a base pose outside it is not used. Unset: anywhere.
  virtual std::optional<Eigen::AlignedBox3d> workspace() const { return std::nullopt; }
};

/// The simulator's side of the simulated scanner: where the scanner truly stands
/// (GROUND_TRUTH_POSE with the mount height). Only SimScanBackend reads it, to place the simulated
/// scan; the pose written with the scan is the node's (the estimate).
class SimTruthPose {
 public:
  SimTruthPose(Bus& bus, double sensor_height_m, std::optional<Eigen::AlignedBox3d> workspace = std::nullopt);
  SimTruthPose(const SimTruthPose&) = delete;
  SimTruthPose& operator=(const SimTruthPose&) = delete;
  /// The scanner's true pose (sensor -> world); unset before the first GROUND_TRUTH_POSE.
  std::optional<Eigen::Isometry3d> sensorPose() const;

 private:
  Bus& bus_;
  double height_m_;
  PoseGate gate_;
  std::optional<Eigen::Isometry3d> base_;
};

/// The Embree scanner simulation on the ground-truth mesh.
class SimScanBackend : public ScanBackend {
 public:
  SimScanBackend(const sim::MeshScene& scene, sim::ScanSpec spec) : scene_(scene), spec_(std::move(spec)) {}
  /// Simulates at `truth`'s pose (the scanner's true place) instead of the pose the node passes
  /// (its estimate); throws in acquire() while `truth` has no pose. nullptr: at the node's pose.
  void simulateAt(const SimTruthPose* truth) { truth_ = truth; }
  AcquiredScan acquire(const Eigen::Isometry3d& sensor_pose_world, std::uint64_t seed) override;
  std::string name() const override { return "sim:" + spec_.model.name; }
  /// The mesh's box (the hall's shell).
  std::optional<Eigen::AlignedBox3d> workspace() const override { return scene_.bounds(); }

 private:
  const sim::MeshScene& scene_;
  sim::ScanSpec spec_;
  const SimTruthPose* truth_ = nullptr;
};

/// The pose ess-leica writes with a scan: the robot's estimate, or the simulator's (tests).
enum class LeicaPoseSource { Localization, GroundTruth };

struct LeicaConfig {
  double duration_s = 180.0;       ///< simulated scan duration (BLK360: about 3 min)
  int sectors = 12;                ///< progress steps: 12 sectors of 30 deg (Sec. 2.3)
  double sensor_height_m = 1.0;    ///< scanner origin above the base's floor point
  std::string out_dir = "scans";   ///< where scan files go (created)
  std::string format = "pcd";      ///< pcd: the organised scanner-frame grid (docs/scan-format.md)
  double moving_v_mps = 0.01;      ///< faster than this (or turning) counts as moving
  double moving_w_radps = 0.01;
  std::uint64_t seed = 1;          ///< noise seed; request k uses seed + request_id
  /// LOCALIZATION_POSE (estimated) or GROUND_TRUTH_POSE (simulation tests; flagged ground_truth).
  LeicaPoseSource pose_source = LeicaPoseSource::Localization;
  void checkValid() const;
};

class LeicaNode {
 public:
  /// Removes stale temporary files of a killed writer in out_dir.
  LeicaNode(Bus& bus, LeicaConfig cfg, ScanBackend& backend);
  bool busy() const { return job_.has_value(); }
  std::size_t done() const { return done_; }
  /// Requests for a scan already on disk, answered with its SCAN_DONE again.
  std::size_t reannounced() const { return reannounced_; }
  std::size_t refused() const { return refused_; }
  /// Poses from the bus not used (outside the workspace).
  std::size_t posesRejected() const { return pose_gate_.rejected(); }

 private:
  struct Job {
    std::int64_t request_id = 0;
    std::string path;
    std::int64_t start_us = 0, end_us = 0;
    int sectors_done = 0;
    Eigen::Isometry3d sensor_pose{Eigen::Isometry3d::Identity()};
  };
  void onRequest(const ess_msgs::scan_request_t& r);
  void onTick(std::int64_t utime, std::int64_t step_us);
  void fail(std::int64_t request_id, std::int8_t code, const std::string& reason);
  void progress(const Job& j, std::int8_t state, std::int64_t utime);
  void finish(std::int64_t utime);
  bool moving() const;

  Bus& bus_;
  LeicaConfig cfg_;
  ScanBackend& backend_;
  SimTime time_;
  PoseGate pose_gate_;
  std::optional<Eigen::Isometry3d> base_pose_;
  std::optional<ess_msgs::controller_state_t> base_state_;
  NewestOnly pose_order_, base_order_;  // late poses / BASE_STATE are stale
  std::optional<Job> job_;
  std::size_t done_ = 0, refused_ = 0, reannounced_ = 0;
};

}  // namespace ess::nodes
