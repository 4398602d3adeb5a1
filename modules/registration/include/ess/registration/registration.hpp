#pragma once
// Terrestrial scan registration (issue #13, thesis Sec. 3.6.2: "the registration algorithm finds
// overlapping data in individual point clouds and matches them"), the way Leica's Cyclone
// REGISTER 360 does it, then anchored to the hall:
//  1. every scan as a voxel pyramid in its scanner frame (PreparedScan; the raw points are dropped);
//  2. links between overlapping scans (shared cells on the estimated poses), each registered by
//     robust point-to-plane ICP coarse to fine: overlap, residual, correction, a 6x6 information
//     matrix, and a status (ok, weak, failed, degenerate: a corridor that does not constrain its
//     axis is flagged, never silently accepted);
//  3. a pose graph of the usable links optimised globally (Levenberg-Marquardt on SE(3)); links
//     the optimum disagrees with fail and the graph is optimised again;
//  4. the largest connected block anchored rigidly to the prior's parts that do not move (the hall
//     shell: floor, walls, roof, pillars; objects never), with robust weights; then each scan's own
//     fit on the shell joins the graph as a factor (with its information: only what the shell it
//     sees constrains) and the graph is optimised once more without a fixed node.
// A scan outside the anchored block is "failed" and keeps no registered pose: it is never merged
// at a wrong one. Pure: no files, no clock; the scans' ground truth is never an input.

#include "ess/common/progress.hpp"
#include "ess/registration/config.hpp"
#include "ess/world/mesh.hpp"
#include "ess/world/scene.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ess::registration {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// A pose increment (omega, v): rotation vector (rad) and translation (m), applied on the left:
/// X(d) * T maps q to R(omega) q + v. The parameterisation of every information matrix here.
Eigen::Isometry3d increment(const Vector6d& d);
/// The inverse of increment() for a transform near the identity: (rotation vector, translation).
Vector6d incrementOf(const Eigen::Isometry3d& X);

/// A scan ready for registration: its voxel pyramid (centroids, scanner frame) and its estimated
/// pose (scanner -> hall). Non-copyable, movable. Thread-safe once built (const members).
class PreparedScan {
 public:
  /// `points_scanner`: the scan's points in its own frame (NaN or non-finite points are skipped;
  /// those nearer than min_range_m or farther than max_range_m are not used).
  PreparedScan(std::string name, const std::vector<Eigen::Vector3f>& points_scanner,
               const Eigen::Isometry3d& initial_pose, const RegistrationConfig& config, std::uint64_t seed);
  ~PreparedScan();
  PreparedScan(PreparedScan&&) noexcept;
  PreparedScan& operator=(PreparedScan&&) noexcept;
  PreparedScan(const PreparedScan&) = delete;
  PreparedScan& operator=(const PreparedScan&) = delete;

  const std::string& name() const;
  const Eigen::Isometry3d& initialPose() const;
  std::size_t levels() const;
  double voxel(std::size_t level) const;
  /// Voxel centroids of a level, scanner frame.
  const std::vector<Eigen::Vector3f>& points(std::size_t level) const;
  /// The level's fixed random subset (indices into points()) this scan brings as a link's moving side.
  const std::vector<std::uint32_t>& sample(std::size_t level) const;
  /// Normals of sample(level), unit length, or zero where the neighbourhood is not planar.
  const std::vector<Eigen::Vector3f>& sampleNormals(std::size_t level) const;
  /// Points of the scan before downsampling (within the range limits).
  std::size_t rawPoints() const;

  /// Opaque implementation (the nearest-neighbour index).
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// The prior's parts that do not move, sampled with face normals, with a nearest-neighbour index.
class HallShell {
 public:
  /// Samples `mesh` (e.g. world::Scene::shell) at `density_per_m2`.
  HallShell(const world::Mesh& mesh, double density_per_m2, std::uint64_t seed);
  /// The scene's shell (floor, walls, roof, pillars); never its objects.
  static HallShell fromScene(const world::Scene& prior, const RegistrationConfig& config);
  ~HallShell();
  HallShell(HallShell&&) noexcept;
  HallShell& operator=(HallShell&&) noexcept;
  HallShell(const HallShell&) = delete;
  HallShell& operator=(const HallShell&) = delete;
  std::size_t size() const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

enum class LinkStatus { Ok, Weak, Failed, Degenerate };
const char* toString(LinkStatus s);

/// One registered pair: `to`'s pose in `from`'s frame.
struct Link {
  std::size_t from = 0, to = 0;      ///< scan indices
  double overlap = 0;                ///< shared overlap cells / the smaller scan's cells
  LinkStatus status = LinkStatus::Failed;
  std::string reason;                ///< why weak, failed or degenerate ("" when ok)
  Eigen::Isometry3d initial{Eigen::Isometry3d::Identity()};   ///< from the estimated poses
  Eigen::Isometry3d relative{Eigen::Isometry3d::Identity()};  ///< registered
  double correction_m = 0, correction_rad = 0;  ///< relative vs initial
  double residual_rms_m = 0;         ///< point-to-plane RMS of the inliers (finest level)
  double inlier_fraction = 0;        ///< inliers / paired points (finest level)
  std::size_t correspondences = 0;   ///< paired points (finest level)
  Matrix6d information{Matrix6d::Zero()};  ///< of `relative`, left increments in `from`'s frame
  double min_eigenvalue = 0;         ///< of the information per paired point, rotations scaled by the RMS radius
  int iterations = 0;                ///< Gauss-Newton iterations, all levels
  bool in_graph = false;             ///< used by the final pose graph
  double graph_error_m = 0, graph_error_rad = 0;  ///< optimised graph vs this link
};

enum class ScanStatus { Registered, Failed };
const char* toString(ScanStatus s);

struct ScanResult {
  std::string name;
  ScanStatus status = ScanStatus::Failed;
  std::string reason;                 ///< why failed ("" when registered)
  Eigen::Isometry3d initial_pose{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};  ///< registered (== initial_pose when failed)
  double correction_m = 0, correction_rad = 0;            ///< pose vs initial_pose
  int links = 0;                      ///< usable links (ok or weak, in the graph)
  int links_tried = 0;                ///< links of any status
};

/// The block's rigid anchoring on the hall shell.
struct AnchorResult {
  bool ok = false;
  std::string reason;
  std::size_t points = 0, inliers = 0;
  double residual_rms_m = 0;
  double min_eigenvalue = 0;          ///< per inlier, rotations scaled by the RMS radius
  bool degenerate = false;            ///< the shell does not constrain every direction (a warning)
  Eigen::Isometry3d correction{Eigen::Isometry3d::Identity()};  ///< hall <- graph frame
  double correction_m = 0, correction_rad = 0;
};

struct RegistrationResult {
  std::vector<ScanResult> scans;      ///< input order
  std::vector<Link> links;
  AnchorResult anchor;
  std::size_t block_size = 0;         ///< scans in the anchored block
  int graph_iterations = 0;
  int graph_rounds = 0;               ///< optimisations (links found inconsistent cause another)
  std::size_t shell_factors = 0;      ///< scans whose own fit on the shell joined the final graph
  std::vector<std::string> warnings;  ///< weak, failed, degenerate links; scans joining no other; the anchor
  std::size_t registered() const;
};

/// Overlap of two scans on their estimated poses (the test that decides which pairs get a link).
double overlapFraction(const PreparedScan& a, const PreparedScan& b, const RegistrationConfig& config);

/// Registers `to` against `from` from their estimated poses (or from `initial`, `to` in `from`'s
/// frame, when given): the link's fields except in_graph and graph_error_*.
Link registerPair(const PreparedScan& from, const PreparedScan& to, std::size_t from_index, std::size_t to_index,
                  const RegistrationConfig& config, const Eigen::Isometry3d* initial = nullptr);

/// The whole registration. Progress counts links. Throws std::invalid_argument for a bad config.
RegistrationResult registerScans(const std::vector<const PreparedScan*>& scans, const HallShell& shell,
                                 const RegistrationConfig& config, const ProgressFn& progress = {});

}  // namespace ess::registration
