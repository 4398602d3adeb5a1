#pragma once
// The robot of ess-offline (Sec. 4.2): a point scanner placed exactly at each goal. The LiDAR
// (while driving and at the SPs) and the terrestrial scanner are ray-traced on the truth's mesh
// with the seeds of ess-offline; after every scan the coverage scores of both scanners' models
// against the truth (evaluation: the mission core never sees the truth).

#include "ess/io/scan_io.hpp"
#include "ess/mission/mission_core.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"

#include <cstdint>

namespace ess::pipeline {

class OfflineRobot {
 public:
  /// `truth_mesh` and `truth` must outlive the robot. `seed`: the scan noise (the mission seed).
  /// `pose_error`: the error of the pose written with each terrestrial scan (SpScans::file).
  OfflineRobot(const sim::MeshScene& truth_mesh, const raycast::StateGrid& truth, const sim::AngComb& scanners,
               std::uint64_t seed, double lidar_spacing_m, PoseErrorModel pose_error = {});

  /// GoTo / ReturnToStart: the LiDAR along the planned path (one scan every lidar_spacing_m,
  /// heading along the path) fed to the core, then the goal reached exactly.
  void drive(const mission::Action& go, mission::MissionCore& core);

  /// The scans of one ScanHere.
  struct SpScans {
    ScanRecord record;               ///< the core's SP with the points and the scores
    Eigen::Isometry3d terrestrial_pose{Eigen::Isometry3d::Identity()};  ///< the true pose
    io::Scan file;                   ///< what the scan file holds: the grid, the ESTIMATED pose (pose_error)
    io::ScanTruth truth;             ///< its truth file: the true pose and the labels
    bool reused = false;             ///< read back from the scan file of an interrupted run
  };
  /// false (scans not saved, as in a sweep): SpScans::file and ::truth stay empty and the
  /// terrestrial returns go to the model without the grid of the file; the returns are the same
  /// (each snapped to its cell's direction at its float range, as the file stores it), so are
  /// the models and the scores. Default true.
  void keepFiles(bool keep) { keep_files_ = keep; }
  /// Resuming an interrupted mission: a terrestrial scan whose files DIR/scan_NN.pcd and
  /// scan_NN.truth exist, read, and were taken at the same true pose is read back instead of
  /// simulated (the same points, so the mission goes on exactly as it would have); the LiDAR,
  /// cheap, is simulated again.
  void reuseScansFrom(std::string dir) { reuse_dir_ = std::move(dir); }
  /// ScanHere: the LiDAR scan and the terrestrial scan at the SP, yaw along the last leg; the
  /// LiDAR fed to the core, the terrestrial scan to the terrestrial model, then the scan reported
  /// done and scored.
  SpScans scan(const mission::Action& scan_here, mission::MissionCore& core);

  /// Every terrestrial scan integrated (as the LiDAR's model, without filters).
  const raycast::StateGrid& terrestrialModel() const { return ter_.grid(); }
  /// Wall time of the robot's parts so far (simulation, integration, static estimate, scoring).
  const MissionProfile& profile() const { return prof_; }

 private:
  bool readBack(std::uint64_t index, SpScans& s);
  const sim::MeshScene& mesh_;
  const raycast::StateGrid& truth_;
  sim::AngComb comb_;
  std::uint64_t seed_;
  double lidar_spacing_m_;
  PoseErrorModel pose_error_;
  std::string reuse_dir_;
  nbs::DynamicModel ter_;
  nbs::IntegrateOptions ter_opt_;
  std::uint64_t drive_scans_ = 0;
  bool keep_files_ = true;
  // The scanners' direction sets and the scans' buffers, kept from scan to scan (a terrestrial
  // scan at 0.1 deg is 5.4 M rays: no per-scan recomputation, allocation and page faults).
  std::vector<Eigen::Vector3f> lidar_dirs_, ter_dirs_;
  sim::SimulatedScan lidar_scan_, ter_scan_;
  MissionProfile prof_;
};

/// "scans/scan_NN.pcd": where an offline mission keeps its terrestrial scan number `index` (its
/// truth beside it: io::truthPathOf).
std::string offlineScanName(std::uint64_t index);

}  // namespace ess::pipeline
