#pragma once
// ess-slam's classes: SlamCore (the localizer of ess::localization with what a process adds: the
// tag detections of the camera images, the trajectory, the map picture, the counters and the run
// directory's files) and SlamNode (SlamCore on the bus: LIDAR_SCAN, ODOMETRY, CAMERA_IMAGE in,
// LOCALIZATION_POSE out at the LiDAR rate). It never subscribes to GROUND_TRUTH_POSE and never
// reads a scan's or an image's sensor pose (the simulator's truth): both are overwritten before
// the localizer sees them. The offline drivers feed an LCM log (in log order, over an in-process
// memq:// bus, no network) or an MRPT rawlog.

#include "ess/common/json.hpp"
#include "ess/common/params.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/io/rawlog_io.hpp"
#include "ess/localization/localizer.hpp"
#include "ess/nodes/bus.hpp"

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ess::nodes {

/// [slam]: ess-slam's own settings (the localizer's are [localization]).
struct SlamConfig {
  double occupancy_resolution_m = 0.1;   ///< cell of map.png (the map cloud is voxelized at [localization] map_cloud_voxel_m)
  double occupancy_min_z_m = 0.2;        ///< map points from this height (world) are obstacles
  double occupancy_max_z_m = 2.0;        ///< up to this height
  int occupancy_min_points = 1;          ///< points in a cell to call it occupied
  bool use_camera = true;                ///< detect tags on CAMERA_IMAGE
  double flush_every_s = 10.0;           ///< s of sensor time between atomic rewrites of trajectory.tum (0: only at the end)
  double start_x_m = 0, start_y_m = 0, start_yaw_rad = 0;  ///< initial pose (options override)
  double state_period_s = 0.2;           ///< s of sensor time between rewrites of the state file under ess-launch (0: every pose)
  double map_state_period_s = 2.0;       ///< s of sensor time between rewrites of the state's planar map (when it grew)
};
void declare(params::Schema& s, SlamConfig& c);

/// A tag detector: the tags of one grey image (row-major, no padding) with their poses for a tag
/// of edge 1 m (SlamCore scales by the marker map's sizes) and the tag centre seen in pixels.
struct RawTag {
  int id = -1;
  int hamming = 0;
  double decision_margin = 0;
  Eigen::Vector2d center_px{Eigen::Vector2d::Zero()};
  Eigen::Isometry3d tag_in_camera_unit{Eigen::Isometry3d::Identity()};
};
using TagDetectorFn = std::function<std::vector<RawTag>(const std::vector<std::uint8_t>& gray, int width, int height,
                                                        double fx, double fy, double cx, double cy)>;

/// ess-slam's own counters (the localizer's are localization::Counters).
struct SlamCounters {
  long images = 0, images_rejected = 0, detections = 0;
  long odometry_rejected = 0;       ///< NaN, repeated or older than the last
  long scans_rejected_before = 0;   ///< repeated or older LiDAR times (before the localizer)
  long published = 0;
};

class SlamCore {
 public:
  /// With a `flush_dir`, trajectory.tum is rewritten there (atomically) every [slam] flush_every_s
  /// of sensor time (the scans' times), so a crash loses at most that much of the trajectory.
  SlamCore(localization::LocalizerConfig cfg, std::vector<localization::MapMarker> markers, const Eigen::Isometry3d& initial,
           SlamConfig sc, TagDetectorFn detector = {}, std::string flush_dir = {});
  SlamCore(const SlamCore&) = delete;
  SlamCore& operator=(const SlamCore&) = delete;

  /// A sweep; its sensor_pose_world is discarded. The estimate when the localizer used it.
  std::optional<localization::Estimate> addLidar(sensors::RangeImage scan);
  void addOdometry(const localization::OdometrySample& odo);
  /// Detects the tags (when there is a detector and [slam] use_camera) and fuses them.
  void addImage(const sensors::CameraImage& image);

  const std::vector<localization::StampedPose>& trajectory() const { return trajectory_; }
  const std::vector<localization::Estimate>& estimates() const { return estimates_; }
  const localization::Counters& counters() const { return loc_.counters(); }
  /// The last odometry sample the localizer took (none yet: nullopt).
  const std::optional<localization::OdometrySample>& lastOdometry() const { return last_odometry_; }
  const SlamCounters& slamCounters() const { return counters_; }
  SlamCounters& slamCounters() { return counters_; }
  /// How many periodic rewrites of trajectory.tum (flush_dir) were written.
  long flushes() const { return flushes_; }
  localization::Estimate estimate() const { return loc_.estimate(); }
  std::vector<Eigen::Vector3f> mapPoints() const { return loc_.mapPoints(); }
  std::vector<Eigen::Vector2f> planarMap() const { return loc_.planarMap(); }
  void seedPlanarMap(const std::vector<Eigen::Vector2f>& points) { loc_.seedPlanarMap(points); }
  /// Counters and what was used, for summary.json ("slam": {...}).
  Json summary() const;
  /// trajectory.tum, map.ply, map.png (+ map.yaml: its scale and origin), summary.json (with
  /// `extra` merged in), each written atomically into `run_dir` (created).
  void writeOutputs(const std::string& run_dir, const Json& extra = Json::object()) const;

 private:
  localization::LocalizerConfig cfg_;
  SlamConfig sc_;
  localization::Localizer loc_;
  std::map<int, double> sizes_;
  TagDetectorFn detector_;
  std::vector<localization::StampedPose> trajectory_;
  std::vector<localization::Estimate> estimates_;
  SlamCounters counters_;
  std::optional<std::int64_t> last_odo_, last_scan_, last_image_;
  std::optional<localization::OdometrySample> last_odometry_;
  long markers_seen_ = 0;
  std::string flush_dir_;
  std::optional<std::int64_t> last_flush_;
  long flushes_ = 0;
};

/// Writes `traj` as TUM (t x y z qx qy qz qw, one pose a line).
std::string formatTum(const std::vector<localization::StampedPose>& traj);
/// Parses TUM text (comments '#'); throws ess::ParseError naming `file` and the line.
std::vector<localization::StampedPose> parseTum(const std::string& text, const std::string& file);

/// SlamCore on the bus. In a lockstep simulation it acknowledges each SIM_CLOCK tick once the
/// messages before it (the previous tick's LiDAR scan) are handled, so the clock never runs ahead
/// of the localization; without SIM_CLOCK (the field, a log) the clock plays no part.
/// ess-slam's state under ess-launch (ESS_RUN_DIR/<name>.state, as ess-husky's): the last pose
/// it published with the odometry sample it had then, rewritten atomically every [slam]
/// state_period_s of sensor time. A respawned ess-slam starts at that pose, and is fed that
/// odometry sample first so that its odometry predicts the motion since the write (in lockstep
/// the clock waits for it: there is none). A file of another launcher (its parent pid differs), or
/// one that does not parse, is ignored (logged). Without it a respawned ess-slam started again at
/// the start pose, metres from the robot.
/// Beside it, <path>.map holds the planar ICP map (binary float32 x y, under the same parent
/// check), rewritten every `map_period_s` of sensor time when it grew: a respawn seeds its
/// localizer with it, so the scans after a kill while driving align to the map built so far
/// instead of starting a new one (0.14-0.44 m off at the next SPs without it, with random kills).
class SlamStateFile {
 public:
  SlamStateFile() = default;  ///< no file: never resumes, never writes
  /// Reads `path` when it exists (a resume).
  SlamStateFile(std::string path, std::string process, double period_s, double map_period_s = 2.0);
  bool resumed() const { return resumed_; }
  /// The saved pose after a resume, else `otherwise`.
  Eigen::Isometry3d startPose(const Eigen::Isometry3d& otherwise) const;
  /// After a resume: feeds the saved odometry sample to `core`, and seeds it with the saved map.
  void prime(SlamCore& core) const;
  /// After each published estimate: rewrites the file once period_s of sensor time has passed
  /// (and the map file once map_period_s has, when `core` is given and its map grew).
  void update(const localization::Estimate& e, const std::optional<localization::OdometrySample>& odometry,
              const SlamCore* core = nullptr);
  long writes() const { return writes_; }
  long mapWrites() const { return map_writes_; }
  /// The map points read back on a resume.
  std::size_t resumedMapPoints() const { return map_.size(); }

 private:
  std::string path_, process_;
  double period_s_ = 0.2;
  bool resumed_ = false;
  double x_ = 0, y_ = 0, yaw_ = 0;
  std::optional<localization::OdometrySample> odometry_;
  std::optional<std::int64_t> last_write_, last_map_write_;
  long writes_ = 0, map_writes_ = 0;
  double map_period_s_ = 2.0;
  std::vector<Eigen::Vector2f> map_;
  std::size_t map_written_size_ = 0;
};

class SlamNode {
 public:
  /// With a `state`, a resumed one primes `core` and every published pose updates it.
  SlamNode(Bus& bus, SlamCore& core, SlamStateFile* state = nullptr);
  /// The channels it subscribes to (never GROUND_TRUTH_POSE).
  static std::vector<std::string> channels();
  std::size_t published() const { return static_cast<std::size_t>(core_.slamCounters().published); }

 private:
  Bus& bus_;
  SlamCore& core_;
  SimTime time_;
  SlamStateFile* state_ = nullptr;
};

/// An LCM log fed to `core` in log order through a memq:// bus and a SlamNode (no network):
/// messages are decoded as on the live bus (a malformed one is counted); LOCALIZATION_POSE is
/// published on that bus only. Returns what the log held.
struct LogReplay {
  io::LcmLogReport log;
  long lidar = 0, odometry = 0, images = 0, other = 0, malformed = 0;
};
LogReplay replayLcmLog(const std::string& path, SlamCore& core);

/// A rawlog laser as a range image (planar: one row at elevation 0, exact columns; 3D: points
/// binned by elevation and azimuth).
sensors::RangeImage rangeImageOf(const io::RawlogLaser& laser);
/// The LiDAR mount and the band of heights the planar ICP uses, for a rawlog's first laser (a 2D
/// laser's plane, whatever its height).
void adaptToRawlog(localization::LocalizerConfig& cfg, const std::vector<io::RawlogRecord>& records);
/// Feeds a rawlog's records in time order.
void feedRawlog(const std::vector<io::RawlogRecord>& records, SlamCore& core);

/// An LCM log (LIDAR_SCAN, ODOMETRY) as rawlog records: the OS0 scans as 3D point clouds, or with
/// `planar` as 2D scans (per azimuth column the nearest return whose height above the floor lies
/// in [min_z_m, max_z_m]: what a 2D laser at the LiDAR's height would see of the obstacles), the
/// odometry as CObservationOdometry. The scans' sensor pose in the message (truth) is not used:
/// the mount is `base_T_lidar`.
struct ExportOptions {
  bool planar = false;
  double min_z_m = 0.2, max_z_m = 2.0;
  int planar_rays = 1024;
};
std::vector<io::RawlogRecord> lcmLogToRawlog(const std::string& lcm_log, const Eigen::Isometry3d& base_T_lidar,
                                             const ExportOptions& opt, LogReplay* stats = nullptr);

}  // namespace ess::nodes
