// The localizer: planar ICP-SLAM (MRPT CICP on point maps) predicted by the wheel odometry, with
// AprilTag markers, fused in an EKF on SE(2). See docs/localization.md.
#include "ess/localization/localizer.hpp"

#include <mrpt/graphs/CNetworkOfPoses.h>
#include <mrpt/graphslam/levmarq.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/slam/CICP.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <deque>
#include <unordered_map>
#include <unordered_set>

namespace ess::localization {
namespace {

constexpr double kRad = M_PI / 180.0;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

/// a (+) b on SE(2).
Vec3 compose(const Vec3& a, const Vec3& b) {
  const double c = std::cos(a.z()), s = std::sin(a.z());
  return Vec3(a.x() + c * b.x() - s * b.y(), a.y() + s * b.x() + c * b.y(), wrap(a.z() + b.z()));
}
/// (-)a (+) b on SE(2): b in a's frame.
Vec3 between(const Vec3& a, const Vec3& b) {
  const double c = std::cos(a.z()), s = std::sin(a.z());
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  return Vec3(c * dx + s * dy, -s * dx + c * dy, wrap(b.z() - a.z()));
}

std::uint64_t cellKey(std::int64_t i, std::int64_t j, std::int64_t k = 0) {
  return (static_cast<std::uint64_t>(i & 0x1FFFFF) << 42) | (static_cast<std::uint64_t>(j & 0x1FFFFF) << 21) |
         static_cast<std::uint64_t>(k & 0x1FFFFF);
}

bool finiteOdo(const OdometrySample& o) {
  return std::isfinite(o.x_m) && std::isfinite(o.y_m) && std::isfinite(o.yaw_rad) && std::isfinite(o.v_mps) &&
         std::isfinite(o.w_radps);
}

}  // namespace

std::vector<Eigen::Vector3f> filterFloorReflections(const std::vector<Eigen::Vector3f>& points, double floor_z_m,
                                                    double tolerance_m, long* removed, long* kept_floor) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  long rm = 0, fl = 0;
  const float below = static_cast<float>(floor_z_m - tolerance_m), above = static_cast<float>(floor_z_m + tolerance_m);
  for (const auto& p : points) {
    if (!(p.z() >= below)) {  // also drops a NaN height
      ++rm;
      continue;
    }
    if (p.z() <= above) ++fl;
    out.push_back(p);
  }
  if (removed) *removed = rm;
  if (kept_floor) *kept_floor = fl;
  return out;
}

struct Localizer::Impl {
  LocalizerConfig cfg;
  std::unordered_map<int, MapMarker> markers;
  Counters counters;

  // The EKF state (world frame) at t_state, and the odometry pose it was predicted with.
  Vec3 x = Vec3::Zero();
  Mat3 P = Mat3::Zero();
  std::int64_t t_state = std::numeric_limits<std::int64_t>::min();
  bool have_odo_ref = false;
  Vec3 odo_ref = Vec3::Zero();
  std::deque<OdometrySample> odo;  // time-ordered
  std::int64_t last_odo_t = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_lidar_t = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_marker_t = std::numeric_limits<std::int64_t>::min();
  std::string source = "init";
  bool degenerate = false;
  Eigen::Vector2d weak = Eigen::Vector2d::Zero();
  double goodness = 0, ratio = 1;

  // The map: planar ICP points (one per map_voxel_m cell, world frame) in tiles, and the 3D
  // cloud. ICP and the point-to-line terms run against `map2d`, the submap of the tiles within
  // submap_radius_m of the last keyframe (rebuilt at keyframes only: its k-d tree is built once
  // per keyframe, not per scan).
  static constexpr double kTile = 4.0;  // m
  /// The line fitted to a target point's icp_normal_neighbours neighbours (its mean and normal),
  /// computed on first use and kept until the target is rebuilt: the scans between two keyframes
  /// pair with the same map points, so each normal is fitted once, not once per pairing.
  struct LineFit {
    float mx = 0, my = 0, nx = 0, ny = 0;
    std::int8_t state = 0;  // 0 not fitted yet, 1 a line, 2 not a line
  };
  /// Points an alignment runs against, with their line fits.
  struct Target {
    mrpt::maps::CSimplePointsMap pts;
    std::vector<LineFit> fits;
    void reset() { fits.assign(pts.size(), LineFit{}); }
  };
  Target sub;  // the submap
  mrpt::maps::CSimplePointsMap& map2d = sub.pts;
  std::unordered_map<std::uint64_t, Eigen::Vector2f> map_cells;
  std::unordered_map<std::uint64_t, std::vector<Eigen::Vector2f>> tiles;
  std::unordered_map<std::uint64_t, Eigen::Vector3f> cloud;
  bool have_keyframe = false;
  Vec3 last_keyframe = Vec3::Zero();
  // The pose graph: keyframes (their planar points and the 3D points they added to the cloud,
  // base frame) and edges (consecutive keyframes: the estimate's relative pose; loops: ICP).
  struct Keyframe {
    Vec3 pose = Vec3::Zero();
    std::vector<Eigen::Vector2f> band;
    std::vector<Eigen::Vector3f> cloud;
    double path_m = 0;
  };
  struct Edge {
    std::size_t from = 0, to = 0;
    Vec3 rel = Vec3::Zero();
    Mat3 info = Mat3::Identity();
  };
  std::vector<Keyframe> kfs;
  std::vector<Edge> edges;
  double path_m = 0;
  long last_loop_kf = -1000000;
  // Dense planar voxel grid of prepare() (cell -> slot in its accumulator, -1 when empty).
  std::vector<int> vox_slot;
  int vox_n = 0;
  double vox_half = 0;
  mrpt::slam::CICP icp;

  // Direction table of the last range image's geometry (base-frame rotation applied).
  int dir_rows = -1, dir_cols = -1;
  float dir_az0 = 0;
  std::vector<float> dir_elev;
  std::vector<Eigen::Vector3f> dirs;

  Impl(const LocalizerConfig& c, std::vector<MapMarker> mm, const Eigen::Isometry3d& init) : cfg(c) {
    for (auto& m : mm) markers[m.id] = m;
    x = Vec3(init.translation().x(), init.translation().y(), yawOf(init.linear()));
    P = Vec3(std::pow(cfg.initial_sigma_xy_m, 2), std::pow(cfg.initial_sigma_xy_m, 2),
             std::pow(cfg.initial_sigma_yaw_deg * kRad, 2))
            .asDiagonal();
    auto& o = icp.options;
    o.ICP_algorithm = mrpt::slam::icpClassic;
    o.maxIterations = static_cast<unsigned>(cfg.icp_max_iterations);
    o.thresholdDist = cfg.icp_threshold_m;
    o.thresholdAng = cfg.icp_threshold_deg * kRad;
    o.ALFA = cfg.icp_alfa;
    o.smallestThresholdDist = cfg.icp_smallest_threshold_m;
    o.corresponding_points_decimation = static_cast<std::uint32_t>(cfg.icp_decimation);
    o.skip_cov_calculation = true;  // the information matrix is ours (point-to-line, below)
    o.skip_quality_calculation = true;
    o.onlyUniqueRobust = false;
  }

  // ---- odometry ---------------------------------------------------------------------------
  /// The odometry pose at `t`, interpolated (clamped to the buffer's ends). false: no odometry.
  bool odoAt(std::int64_t t, Vec3& out) const {
    if (odo.empty()) return false;
    auto v = [](const OdometrySample& s) { return Vec3(s.x_m, s.y_m, s.yaw_rad); };
    if (t <= odo.front().utime) {
      out = v(odo.front());
      return true;
    }
    if (t >= odo.back().utime) {
      out = v(odo.back());
      return true;
    }
    auto it = std::lower_bound(odo.begin(), odo.end(), t, [](const OdometrySample& s, std::int64_t tt) { return s.utime < tt; });
    const auto& b = *it;
    const auto& a = *(it - 1);
    const double f = static_cast<double>(t - a.utime) / static_cast<double>(b.utime - a.utime);
    const Vec3 va = v(a), vb = v(b);
    out = Vec3(va.x() + f * (vb.x() - va.x()), va.y() + f * (vb.y() - va.y()), wrap(va.z() + f * wrap(vb.z() - va.z())));
    return true;
  }

  /// The state predicted to `t` with the odometry increment since t_state (x, P unchanged when
  /// there is no odometry).
  void predicted(std::int64_t t, Vec3& xp, Mat3& Pp, Vec3* odo_t = nullptr) const {
    xp = x;
    Pp = P;
    Vec3 o;
    if (!odoAt(t, o)) return;
    if (odo_t) *odo_t = o;
    if (!have_odo_ref) return;
    const Vec3 d = between(odo_ref, o);
    xp = compose(x, d);
    const double c = std::cos(x.z()), s = std::sin(x.z());
    Mat3 F = Mat3::Identity();
    F(0, 2) = -s * d.x() - c * d.y();
    F(1, 2) = c * d.x() - s * d.y();
    Mat3 G = Mat3::Identity();
    G.topLeftCorner<2, 2>() << c, -s, s, c;
    const double dist = d.head<2>().norm(), turn = std::abs(d.z());
    Mat3 Q = Mat3::Zero();
    Q(0, 0) = Q(1, 1) = std::pow(cfg.odom_sigma_xy_per_sqrt_m, 2) * dist + 1e-10;
    Q(2, 2) = std::pow(cfg.odom_sigma_yaw_per_sqrt_rad_deg * kRad, 2) * turn +
              std::pow(cfg.odom_sigma_yaw_per_sqrt_m_deg * kRad, 2) * dist + 1e-12;
    Pp = F * P * F.transpose() + G * Q * G.transpose();
  }

  /// Moves the state to `t` (t >= t_state).
  void predictTo(std::int64_t t) {
    Vec3 xp, o;
    Mat3 Pp;
    const bool has = odoAt(t, o);
    predicted(t, xp, Pp);
    if (has) {
      if (have_odo_ref && (xp - x).norm() > 0) source = "odometry";
      odo_ref = o;
      have_odo_ref = true;
    }
    x = xp;
    P = Pp;
    t_state = std::max(t_state, t);
    // Keep one sample at or before t_state for interpolation.
    while (odo.size() > 2 && odo[1].utime <= t_state) odo.pop_front();
  }

  void addOdometry(const OdometrySample& s) {
    if (!finiteOdo(s)) {
      ++counters.rejected_nan;
      return;
    }
    if (s.utime == last_odo_t) {
      ++counters.rejected_repeated;
      return;
    }
    if (s.utime < last_odo_t) {
      ++counters.rejected_out_of_order;
      return;
    }
    if (!odo.empty()) {
      const auto& b = odo.back();
      const double dt = static_cast<double>(s.utime - b.utime) * 1e-6;
      const double dd = std::hypot(s.x_m - b.x_m, s.y_m - b.y_m);
      if (dd > cfg.odom_max_speed_mps * dt + 0.01) {
        ++counters.rejected_odometry_jump;
        return;
      }
    }
    last_odo_t = s.utime;
    odo.push_back(s);
    ++counters.odometry_used;
    // The first sample is the reference of the first prediction.
    if (!have_odo_ref) {
      odo_ref = Vec3(s.x_m, s.y_m, s.yaw_rad);
      have_odo_ref = true;
      if (t_state == std::numeric_limits<std::int64_t>::min()) t_state = s.utime;
    }
  }

  // ---- LiDAR ------------------------------------------------------------------------------
  void directions(const sensors::RangeImage& s) {
    if (s.rows == dir_rows && s.cols == dir_cols && s.azimuth0_rad == dir_az0 && s.elevation_rad == dir_elev) return;
    dir_rows = s.rows;
    dir_cols = s.cols;
    dir_az0 = s.azimuth0_rad;
    dir_elev = s.elevation_rad;
    const Eigen::Matrix3f R = cfg.base_T_lidar.linear().cast<float>();
    dirs.resize(static_cast<std::size_t>(s.rows) * s.cols);
    for (int r = 0; r < s.rows; ++r)
      for (int c = 0; c < s.cols; ++c) dirs[static_cast<std::size_t>(r) * s.cols + c] = R * s.direction(r, c);
  }

  /// Whether the surface at pixel i (base-frame point p) is vertical: a return in the same column
  /// one elevation row up or down lies within sqrt(tol2) of it horizontally (on a vertical surface
  /// the rays of one column land on one vertical line; on a sloped or horizontal one, or across an
  /// edge, they do not). A return out of the used range is still a neighbour (another surface); a
  /// pixel with no return above or below (a one-row 2D laser, an isolated return) gives no
  /// evidence and is kept.
  bool verticalAt(const sensors::RangeImage& s, std::size_t i, const Eigen::Vector3f& p, float tol2) const {
    const std::size_t cols = static_cast<std::size_t>(s.cols), n = s.range_m.size();
    const Eigen::Vector2f t = cfg.base_T_lidar.translation().head<2>().cast<float>();
    bool any = false;
    for (int k = 0; k < 2; ++k) {
      if (k == 0 && i < cols) continue;
      const std::size_t j = k == 0 ? i - cols : i + cols;
      if (j >= n) continue;
      const float d = s.range_m[j];
      if (!std::isfinite(d) || d <= 0) continue;  // no return: no evidence (a far one is: another surface)
      any = true;
      const Eigen::Vector2f q = t + dirs[j].head<2>() * d;
      if ((q - p.head<2>()).squaredNorm() <= tol2) return true;
    }
    return !any;
  }

  struct PreparedScan {
    std::vector<Eigen::Vector2f> band;      // planar ICP points (voxel centroids), base frame
  };

  /// Range image -> base-frame points, floor-filtered, the band voxelized (a dense grid over the
  /// range, no hashing). Never reads s.sensor_pose_world (simulator truth).
  PreparedScan prepare(const sensors::RangeImage& s, long& nan_count) {
    directions(s);
    PreparedScan out;
    const Eigen::Vector3f t = cfg.base_T_lidar.translation().cast<float>();
    const float rmin = static_cast<float>(std::max<double>(cfg.min_range_m, s.min_range_m));
    const float rmax = static_cast<float>(std::min<double>(cfg.max_range_m, s.max_range_m));
    const float below = static_cast<float>(cfg.floor_z_m - cfg.floor_tolerance_m);
    const float floor_top = static_cast<float>(cfg.floor_z_m + cfg.floor_tolerance_m);
    const float zlo = static_cast<float>(cfg.band_min_z_m), zhi = static_cast<float>(cfg.band_max_z_m);
    const float inv = static_cast<float>(1.0 / cfg.voxel_m);
    // The grid covers the range around the LiDAR's mount (cells aligned with the hashed voxels'
    // floor(x / voxel) up to the offset, a whole number of cells).
    const double half = std::ceil((static_cast<double>(rmax) + t.head<2>().norm() + 1.0) / cfg.voxel_m) * cfg.voxel_m;
    const int n_side = static_cast<int>(std::lround(2.0 * half / cfg.voxel_m));
    if (n_side != vox_n || half != vox_half) {
      vox_n = n_side;
      vox_half = half;
      vox_slot.assign(static_cast<std::size_t>(n_side) * n_side, -1);
    }
    struct Acc {
      float x = 0, y = 0;
      int n = 0;
      int cell = 0;
    };
    std::vector<Acc> acc;
    acc.reserve(8192);
    const float off = static_cast<float>(half);
    long removed = 0, floor_kept = 0, not_vertical = 0;
    const float vtol2 = static_cast<float>(cfg.band_vertical_tolerance_m * cfg.band_vertical_tolerance_m);
    const std::size_t n = s.range_m.size();
    for (std::size_t i = 0; i < n; ++i) {
      const float d = s.range_m[i];
      if (!std::isfinite(d)) {
        ++nan_count;
        continue;
      }
      if (d < rmin || d > rmax) continue;
      const Eigen::Vector3f p = t + dirs[i] * d;
      if (p.z() < below) {  // a mirror return from the polished floor (Sec. 5.2)
        ++removed;
        continue;
      }
      if (p.z() <= floor_top) ++floor_kept;
      if (p.z() < zlo || p.z() > zhi) continue;
      if (vtol2 > 0 && !verticalAt(s, i, p, vtol2)) {
        ++not_vertical;
        continue;
      }
      const int ix = static_cast<int>((p.x() + off) * inv), iy = static_cast<int>((p.y() + off) * inv);
      if (ix < 0 || iy < 0 || ix >= n_side || iy >= n_side) continue;
      const int cell = iy * n_side + ix;
      int& slot = vox_slot[static_cast<std::size_t>(cell)];
      if (slot < 0) {
        slot = static_cast<int>(acc.size());
        acc.push_back({0, 0, 0, cell});
      }
      Acc& a = acc[static_cast<std::size_t>(slot)];
      a.x += p.x();
      a.y += p.y();
      ++a.n;
    }
    counters.floor_points_removed += removed;
    counters.band_points_not_vertical += not_vertical;
    counters.floor_points_kept += floor_kept;
    // Cells in grid order (deterministic), the grid cleared for the next scan.
    std::sort(acc.begin(), acc.end(), [](const Acc& a, const Acc& b) { return a.cell < b.cell; });
    out.band.reserve(acc.size());
    for (const auto& a : acc) {
      out.band.emplace_back(a.x / a.n, a.y / a.n);
      vox_slot[static_cast<std::size_t>(a.cell)] = -1;
    }
    return out;
  }

  /// The kept points of a scan (floor filtered, every 4th ray), base frame, for the 3D map cloud
  /// (needed at keyframes only).
  std::vector<Eigen::Vector3f> cloudOf(const sensors::RangeImage& s) const {
    std::vector<Eigen::Vector3f> out;
    const Eigen::Vector3f t = cfg.base_T_lidar.translation().cast<float>();
    const float rmin = static_cast<float>(std::max<double>(cfg.min_range_m, s.min_range_m));
    const float rmax = static_cast<float>(std::min<double>(cfg.max_range_m, s.max_range_m));
    const float below = static_cast<float>(cfg.floor_z_m - cfg.floor_tolerance_m);
    out.reserve(s.range_m.size() / 4);
    for (std::size_t i = 0; i < s.range_m.size(); i += 4) {
      const float d = s.range_m[i];
      if (!std::isfinite(d) || d < rmin || d > rmax) continue;
      const Eigen::Vector3f p = t + dirs[i] * d;
      if (p.z() >= below) out.push_back(p);
    }
    return out;
  }

  static std::uint64_t tileOf(float x, float y) {
    return cellKey(static_cast<std::int64_t>(std::floor(x / kTile)), static_cast<std::int64_t>(std::floor(y / kTile)));
  }

  /// map2d := the map points of the tiles within submap_radius_m of `at`.
  void rebuildSubmap(const Vec3& at) {
    map2d.clear();
    const double r = cfg.submap_radius_m;
    const auto i0 = static_cast<std::int64_t>(std::floor((at.x() - r) / kTile)), i1 = static_cast<std::int64_t>(std::floor((at.x() + r) / kTile));
    const auto j0 = static_cast<std::int64_t>(std::floor((at.y() - r) / kTile)), j1 = static_cast<std::int64_t>(std::floor((at.y() + r) / kTile));
    const float r2 = static_cast<float>(r * r), ax = static_cast<float>(at.x()), ay = static_cast<float>(at.y());
    for (auto i = i0; i <= i1; ++i)
      for (auto j = j0; j <= j1; ++j) {
        const auto it = tiles.find(cellKey(i, j));
        if (it == tiles.end()) continue;
        for (const auto& p : it->second)
          if ((p.x() - ax) * (p.x() - ax) + (p.y() - ay) * (p.y() - ay) <= r2) map2d.insertPointFast(p.x(), p.y(), 0.0f);
      }
    map2d.mark_as_modified();
    sub.reset();
  }

  /// Adds a keyframe's points to the map (planar cells and tiles, 3D cloud) at `pose`; returns
  /// the 3D points (base frame) that were new to the cloud.
  std::vector<Eigen::Vector3f> addToMap(const std::vector<Eigen::Vector2f>& band, const std::vector<Eigen::Vector3f>& pts3,
                                        const Vec3& pose) {
    const float c = static_cast<float>(std::cos(pose.z())), s = static_cast<float>(std::sin(pose.z()));
    const float tx = static_cast<float>(pose.x()), ty = static_cast<float>(pose.y());
    // Only what the map lacks joins it: a point with a map point within map_voxel_m is already
    // mapped (by an earlier, less drifted keyframe), so places seen before are not re-drawn. The
    // map's points within map_voxel_m lie in the 3 x 3 cells around the point's cell.
    const double inv = 1.0 / cfg.map_voxel_m;
    const float min_d2 = static_cast<float>(cfg.map_voxel_m * cfg.map_voxel_m);
    std::vector<std::pair<std::uint64_t, Eigen::Vector2f>> fresh;
    fresh.reserve(band.size());
    for (const auto& p : band) {
      const float wx = tx + c * p.x() - s * p.y(), wy = ty + s * p.x() + c * p.y();
      const auto ci = static_cast<std::int64_t>(std::floor(wx * inv)), cj = static_cast<std::int64_t>(std::floor(wy * inv));
      bool near = false;
      for (int di = -1; di <= 1 && !near; ++di)
        for (int dj = -1; dj <= 1 && !near; ++dj) {
          const auto it = map_cells.find(cellKey(ci + di, cj + dj));
          if (it != map_cells.end() && (it->second - Eigen::Vector2f(wx, wy)).squaredNorm() < min_d2) near = true;
        }
      if (!near) fresh.emplace_back(cellKey(ci, cj), Eigen::Vector2f(wx, wy));
    }
    for (const auto& [key, p] : fresh)
      if (map_cells.emplace(key, p).second) tiles[tileOf(p.x(), p.y())].push_back(p);
    const double inv3 = 1.0 / cfg.map_cloud_voxel_m;
    std::vector<Eigen::Vector3f> added;
    for (const auto& p : pts3) {
      const Eigen::Vector3f w(tx + c * p.x() - s * p.y(), ty + s * p.x() + c * p.y(), p.z());
      const auto key = cellKey(static_cast<std::int64_t>(std::floor(w.x() * inv3)), static_cast<std::int64_t>(std::floor(w.y() * inv3)),
                               static_cast<std::int64_t>(std::floor(w.z() * inv3)));
      if (cloud.emplace(key, w).second) added.push_back(p);
    }
    return added;
  }

  /// World-frame planar points into the map's cells and tiles (one per cell).
  void addWorldPlanar(const std::vector<Eigen::Vector2f>& pts) {
    const double inv = 1.0 / cfg.map_voxel_m;
    for (const auto& p : pts) {
      if (!p.allFinite()) continue;
      const auto key = cellKey(static_cast<std::int64_t>(std::floor(p.x() * inv)), static_cast<std::int64_t>(std::floor(p.y() * inv)));
      if (map_cells.emplace(key, p).second) tiles[tileOf(p.x(), p.y())].push_back(p);
    }
  }
  std::vector<Eigen::Vector2f> seeded;  ///< the seeded map (kept through loop closures)

  void seedPlanar(const std::vector<Eigen::Vector2f>& pts) {
    seeded.insert(seeded.end(), pts.begin(), pts.end());
    addWorldPlanar(pts);
    if (map_cells.empty()) return;
    have_keyframe = true;
    last_keyframe = x;
    rebuildSubmap(x);
  }

  void insertKeyframe(const PreparedScan& ps, const sensors::RangeImage& scan, const Vec3& pose) {
    auto added = addToMap(ps.band, cloudOf(scan), pose);
    if (cfg.loop_closure) {
      Keyframe k;
      k.pose = pose;
      k.band = ps.band;
      k.cloud = std::move(added);
      if (!kfs.empty()) {
        path_m += between(kfs.back().pose, pose).head<2>().norm();
        Edge e;
        e.from = kfs.size() - 1;
        e.to = kfs.size();
        e.rel = between(kfs.back().pose, pose);
        const double sxy = cfg.loop_sequential_sigma_m, syaw = cfg.loop_sequential_sigma_deg * kRad;
        e.info = Vec3(1 / (sxy * sxy), 1 / (sxy * sxy), 1 / (syaw * syaw)).asDiagonal();
        edges.push_back(e);
      }
      k.path_m = path_m;
      kfs.push_back(std::move(k));
    }
    last_keyframe = pose;
    have_keyframe = true;
    ++counters.keyframes;
    if (cfg.loop_closure) closeLoop();
    rebuildSubmap(last_keyframe);
  }

  /// Looks for an old keyframe near the newest one; aligns the newest keyframe's points to that
  /// keyframe's neighbourhood (MRPT CICP, then point-to-line); adds the edge; when the loop
  /// disagrees with the graph, optimises it (MRPT optimize_graph_spa_levmarq), moves the state with
  /// the newest keyframe and rebuilds the map from the corrected keyframes.
  void closeLoop() {
    const long k = static_cast<long>(kfs.size()) - 1;
    if (k < 1 || k - last_loop_kf < cfg.loop_min_keyframes_between) return;
    const Keyframe& cur = kfs.back();
    long best = -1;
    double best_d = cfg.loop_radius_m;
    for (long j = 0; j < k; ++j) {
      if (cur.path_m - kfs[j].path_m < cfg.loop_min_path_m) break;  // path_m grows with j
      const double d = (kfs[j].pose.head<2>() - cur.pose.head<2>()).norm();
      if (d < best_d) {
        best_d = d;
        best = j;
      }
    }
    if (best < 0) return;
    last_loop_kf = k;
    ++counters.loop_attempts;
    // The target: keyframes best-2 .. best+2 in best's frame.
    Target tg;
    const Vec3 ref = kfs[best].pose;
    for (long j = std::max(0L, best - 2); j <= std::min(k - 1, best + 2); ++j) {
      const Vec3 rel = between(ref, kfs[j].pose);
      const float c = static_cast<float>(std::cos(rel.z())), s = static_cast<float>(std::sin(rel.z()));
      for (const auto& p : kfs[j].band)
        tg.pts.insertPointFast(static_cast<float>(rel.x()) + c * p.x() - s * p.y(), static_cast<float>(rel.y()) + s * p.x() + c * p.y(), 0.0f);
    }
    tg.pts.mark_as_modified();
    tg.reset();
    if (tg.pts.size() < 50) return;
    mrpt::maps::CSimplePointsMap scan;
    for (const auto& p : cur.band) scan.insertPointFast(p.x(), p.y(), 0.0f);
    scan.mark_as_modified();
    const Vec3 guess = between(ref, cur.pose);
    mrpt::slam::CICP::TReturnInfo info;
    const auto pdf = icp.AlignPDF(&tg.pts, &scan, mrpt::poses::CPosePDFGaussian(mrpt::poses::CPose2D(guess.x(), guess.y(), guess.z())), info);
    const mrpt::poses::CPose2D r = pdf->getMeanVal();
    Vec3 z(r.x(), r.y(), wrap(r.phi()));
    if (info.goodness < cfg.loop_min_goodness || !z.allFinite() || (z - guess).head<2>().norm() > cfg.loop_max_correction_m) return;
    Terms terms;
    z = refine(tg, cur.band, z, terms);
    if (terms.pairs < 50 || (z - guess).head<2>().norm() > cfg.loop_max_correction_m) return;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(terms.H.topLeftCorner<2, 2>());
    if (std::max(0.0, es.eigenvalues()(0)) / std::max(es.eigenvalues()(1), 1e-12) < cfg.degeneracy_ratio) return;  // degenerate
    ++counters.loops_accepted;
    Edge e;
    e.from = static_cast<std::size_t>(best);
    e.to = static_cast<std::size_t>(k);
    e.rel = z;
    e.info = terms.H * (cfg.icp_effective_points / (cfg.icp_sigma_m * cfg.icp_sigma_m));
    edges.push_back(e);
    Vec3 res = z - guess;
    res.z() = wrap(res.z());
    if (res.head<2>().norm() < cfg.loop_min_correction_m && std::abs(res.z()) < cfg.loop_min_correction_m) return;
    optimise();
  }

  void optimise() {
    mrpt::graphs::CNetworkOfPoses2DInf g;
    for (std::size_t i = 0; i < kfs.size(); ++i) g.nodes[i] = mrpt::poses::CPose2D(kfs[i].pose.x(), kfs[i].pose.y(), kfs[i].pose.z());
    for (const auto& e : edges) {
      mrpt::math::CMatrixDouble33 inf;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) inf(a, b) = e.info(a, b);
      g.insertEdge(e.from, e.to, mrpt::poses::CPosePDFGaussianInf(mrpt::poses::CPose2D(e.rel.x(), e.rel.y(), e.rel.z()), inf));
    }
    g.root = 0;
    mrpt::graphslam::TResultInfoSpaLevMarq out;
    mrpt::containers::yaml params = mrpt::containers::yaml::Map();
    params["max_iterations"] = 30;
    mrpt::graphslam::optimize_graph_spa_levmarq(g, out, nullptr, params);
    ++counters.loop_optimisations;
    const Vec3 old_last = kfs.back().pose;
    for (std::size_t i = 0; i < kfs.size(); ++i) {
      const auto& p = g.nodes[i];
      kfs[i].pose = Vec3(p.x(), p.y(), wrap(p.phi()));
    }
    // The state moves with the newest keyframe; the map is rebuilt from the corrected keyframes.
    x = compose(kfs.back().pose, between(old_last, x));
    last_keyframe = kfs.back().pose;
    map_cells.clear();
    tiles.clear();
    cloud.clear();
    addWorldPlanar(seeded);
    for (auto& kf : kfs) {
      auto pts = std::move(kf.cloud);
      kf.cloud = addToMap(kf.band, pts, kf.pose);
    }
  }

  /// Point-to-line terms of the scan at `pose` against the map: the normal at each pairing from
  /// its map neighbours. H = sum J J^T / pairs (x, y, yaw), g = sum J r / pairs.
  struct Terms {
    Mat3 H = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    int pairs = 0;
  };
  std::vector<float> nxs, nys, nd2;

  const LineFit& fitAt(Target& tg, std::size_t idx) {
    LineFit& f = tg.fits[idx];
    if (f.state != 0) return f;
    const std::size_t k = static_cast<std::size_t>(cfg.icp_normal_neighbours);
    float px = 0, py = 0, pz = 0;
    tg.pts.getPoint(idx, px, py, pz);
    tg.pts.kdTreeNClosestPoint2D(px, py, k, nxs, nys, nd2);
    f.state = 2;
    if (nd2.size() < k) return f;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < k; ++j) mean += Eigen::Vector2d(nxs[j], nys[j]);
    mean /= static_cast<double>(k);
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (std::size_t j = 0; j < k; ++j) {
      const Eigen::Vector2d q = Eigen::Vector2d(nxs[j], nys[j]) - mean;
      C += q * q.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
    if (es.eigenvalues()(1) <= 0 || es.eigenvalues()(0) > 0.2 * es.eigenvalues()(1)) return f;  // not a line
    const Eigen::Vector2d nrm = es.eigenvectors().col(0);
    f = {static_cast<float>(mean.x()), static_cast<float>(mean.y()), static_cast<float>(nrm.x()), static_cast<float>(nrm.y()), 1};
    return f;
  }

  Terms pointToLine(Target& tg, const std::vector<Eigen::Vector2f>& band, const Vec3& pose) {
    Terms t;
    const double c = std::cos(pose.z()), s = std::sin(pose.z());
    const std::size_t k = static_cast<std::size_t>(cfg.icp_normal_neighbours);
    if (tg.pts.size() < k) return t;
    if (tg.fits.size() != tg.pts.size()) tg.reset();
    const std::size_t step = std::max<std::size_t>(1, band.size() / 800);
    const float max_d2 = static_cast<float>(std::pow(std::max(2.0 * cfg.icp_smallest_threshold_m, 2.0 * cfg.map_voxel_m), 2));
    for (std::size_t i = 0; i < band.size(); i += step) {
      const double rx = c * band[i].x() - s * band[i].y(), ry = s * band[i].x() + c * band[i].y();
      const double wx = pose.x() + rx, wy = pose.y() + ry;
      float d2 = 0;
      const std::size_t idx = tg.pts.kdTreeClosestPoint2D(static_cast<float>(wx), static_cast<float>(wy), d2);
      if (d2 > max_d2) continue;
      const LineFit& f = fitAt(tg, idx);
      if (f.state != 1) continue;
      const Eigen::Vector2d nrm(f.nx, f.ny);
      const double r = nrm.dot(Eigen::Vector2d(wx - f.mx, wy - f.my));
      // Cauchy weight: pairings far off the line (another surface) count little.
      const double rho = cfg.icp_smallest_threshold_m;
      const double wgt = 1.0 / (1.0 + (r * r) / (rho * rho));
      const Vec3 J(nrm.x(), nrm.y(), nrm.x() * -ry + nrm.y() * rx);
      t.H += wgt * J * J.transpose();
      t.g += wgt * J * r;
      ++t.pairs;
    }
    if (t.pairs > 0) {
      t.H /= static_cast<double>(t.pairs);
      t.g /= static_cast<double>(t.pairs);
    }
    return t;
  }

  /// Refines MRPT's point-to-point result by Gauss-Newton on the point-to-line residuals (the
  /// directions the information leaves free are not moved).
  Vec3 refine(Target& tg, const std::vector<Eigen::Vector2f>& band, Vec3 pose, Terms& last) {
    for (int it = 0; it < 3; ++it) {
      last = pointToLine(tg, band, pose);
      if (last.pairs < 10) return pose;
      // The x-y block decides what is constrained (the yaw's lever arm scales its own row).
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> exy(last.H.topLeftCorner<2, 2>());
      const double ratio_xy = std::max(0.0, exy.eigenvalues()(0)) / std::max(exy.eigenvalues()(1), 1e-12);
      Vec3 step = Vec3::Zero();
      if (ratio_xy >= cfg.degeneracy_ratio) {
        step = -last.H.ldlt().solve(last.g);
      } else {  // solve in the subspace (strong x-y direction, yaw): the weak one is not moved
        Eigen::Matrix<double, 3, 2> B = Eigen::Matrix<double, 3, 2>::Zero();
        B.block<2, 1>(0, 0) = exy.eigenvectors().col(1);
        B(2, 1) = 1.0;
        const Eigen::Matrix2d Hr = B.transpose() * last.H * B;
        step = -B * Hr.ldlt().solve(B.transpose() * last.g);
      }
      if (!step.allFinite()) return pose;
      pose += step;
      pose.z() = wrap(pose.z());
      if (step.head<2>().norm() < 1e-5 && std::abs(step.z()) < 1e-6) break;
    }
    last = pointToLine(tg, band, pose);
    return pose;
  }

  bool addLidar(const sensors::RangeImage& s) {
    ++counters.lidar_scans;
    if (s.rows <= 0 || s.cols <= 0 || s.range_m.size() != static_cast<std::size_t>(s.rows) * s.cols ||
        s.elevation_rad.size() != static_cast<std::size_t>(s.rows)) {
      ++counters.rejected_malformed;
      return false;
    }
    for (float e : s.elevation_rad)
      if (!std::isfinite(e)) {
        ++counters.rejected_nan;
        return false;
      }
    if (!std::isfinite(s.azimuth0_rad)) {
      ++counters.rejected_nan;
      return false;
    }
    if (s.utime == last_lidar_t) {
      ++counters.rejected_repeated;
      return false;
    }
    if (s.utime < last_lidar_t || s.utime < t_state) {
      ++counters.rejected_out_of_order;
      return false;
    }
    long nan_count = 0;
    const PreparedScan ps = prepare(s, nan_count);
    if (ps.band.size() < 20) {
      if (nan_count > 0 && nan_count * 2 >= static_cast<long>(s.range_m.size()))
        ++counters.rejected_nan;
      else
        ++counters.rejected_empty;
      return false;
    }
    counters.nan_ranges += nan_count;
    last_lidar_t = s.utime;
    predictTo(s.utime);
    ++counters.lidar_used;
    if (!have_keyframe) {
      insertKeyframe(ps, s, x);
      return true;
    }
    // ICP of the scan (base frame) against the map (world): the result is world <- base.
    mrpt::maps::CSimplePointsMap scan;
    scan.reserve(ps.band.size());
    for (const auto& p : ps.band) scan.insertPointFast(p.x(), p.y(), 0.0f);
    scan.mark_as_modified();
    mrpt::poses::CPosePDFGaussian init(mrpt::poses::CPose2D(x.x(), x.y(), x.z()));
    mrpt::slam::CICP::TReturnInfo info;
    const auto pdf = icp.AlignPDF(&map2d, &scan, init, info);
    const mrpt::poses::CPose2D r = pdf->getMeanVal();
    Vec3 z(r.x(), r.y(), wrap(r.phi()));
    goodness = info.goodness;
    const Vec3 corr = z - x;
    if (info.goodness < cfg.icp_min_goodness || corr.head<2>().norm() > cfg.icp_max_correction_m ||
        std::abs(wrap(corr.z())) > cfg.icp_max_correction_deg * kRad || !z.allFinite()) {
      ++counters.icp_failed;
      degenerate = false;
      maybeKeyframe(ps, s);
      return true;
    }
    Terms terms;
    const Vec3 zr = refine(sub, ps.band, z, terms);
    const int pairs = terms.pairs;
    const Mat3 Hn = terms.H;
    if ((zr - x).head<2>().norm() <= cfg.icp_max_correction_m) z = zr;
    Mat3 I = Hn * (cfg.icp_effective_points / (cfg.icp_sigma_m * cfg.icp_sigma_m));
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(Hn.topLeftCorner<2, 2>());
    const double lmax = std::max(es.eigenvalues()(1), 1e-12);
    ratio = std::max(0.0, es.eigenvalues()(0)) / lmax;
    degenerate = pairs < 10 || ratio < cfg.degeneracy_ratio;
    if (degenerate) {
      ++counters.degenerate_scans;
      weak = es.eigenvectors().col(0).normalized();
      // Remove every constraint on the translation along the weak direction: the update along
      // it keeps the odometry prediction (and what markers said).
      Mat3 M = Mat3::Identity();
      const Vec3 v(weak.x(), weak.y(), 0.0);
      M -= v * v.transpose();
      I = M * I * M;
    } else {
      weak.setZero();
    }
    // Information-form update with the ICP pose as a measurement of the state.
    Vec3 res = z - x;
    res.z() = wrap(res.z());
    const Mat3 Pn = (P.inverse() + I).inverse();
    x = x + Pn * I * res;
    x.z() = wrap(x.z());
    P = 0.5 * (Pn + Pn.transpose());
    source = "icp";
    maybeKeyframe(ps, s);
    return true;
  }

  void maybeKeyframe(const PreparedScan& ps, const sensors::RangeImage& scan) {
    const Vec3 d = between(last_keyframe, x);
    if (d.head<2>().norm() >= cfg.keyframe_distance_m || std::abs(d.z()) >= cfg.keyframe_angle_deg * kRad)
      insertKeyframe(ps, scan, x);
  }

  // ---- markers ----------------------------------------------------------------------------
  void addMarkers(std::int64_t t, const std::vector<MarkerObservation>& dets) {
    if (dets.empty()) return;
    if (t < t_state || t < last_marker_t) {
      counters.rejected_out_of_order += static_cast<long>(dets.size());
      return;
    }
    last_marker_t = t;
    predictTo(t);
    // AprilTag's tag frame = the marker frame turned 180 deg about x.
    Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();
    flip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
    for (const auto& d : dets) {
      if (!d.tag_in_camera.matrix().allFinite() || !std::isfinite(d.reprojection_error_px)) {
        ++counters.rejected_nan;
        continue;
      }
      const auto it = markers.find(d.id);
      if (it == markers.end()) {
        ++counters.markers_unknown_id;
        continue;
      }
      if (d.reprojection_error_px > cfg.marker_max_reprojection_px || d.hamming > cfg.marker_max_hamming) {
        ++counters.markers_reprojection;
        continue;
      }
      const double dist = d.tag_in_camera.translation().norm();
      if (dist > cfg.marker_max_distance_m) {
        ++counters.markers_distance;
        continue;
      }
      // The tag's centre in the base frame is what a detection measures well (bearing and range);
      // its orientation (the base yaw it implies) is far noisier, so it enters with its own,
      // larger sigma. Measurement z = (tag x, tag y in the base frame, base yaw).
      const Eigen::Vector3d tag_base = cfg.base_T_camera * d.tag_in_camera.translation();
      const Eigen::Isometry3d world_T_base =
          it->second.pose_world * flip * d.tag_in_camera.inverse() * cfg.base_T_camera.inverse();
      const double tilt = std::acos(std::clamp(world_T_base.linear()(2, 2), -1.0, 1.0));
      if (std::abs(tag_base.z() + cfg.floor_z_m - it->second.pose_world.translation().z()) > cfg.marker_max_height_error_m ||
          tilt > cfg.marker_max_tilt_deg * kRad) {
        ++counters.markers_pose_error;
        continue;
      }
      const Eigen::Vector2d m = it->second.pose_world.translation().head<2>();
      const double c = std::cos(x.z()), sn = std::sin(x.z());
      const Eigen::Vector2d dm = m - x.head<2>();
      const Vec3 h(c * dm.x() + sn * dm.y(), -sn * dm.x() + c * dm.y(), x.z());
      Mat3 H = Mat3::Zero();
      H(0, 0) = -c;
      H(0, 1) = -sn;
      H(1, 0) = sn;
      H(1, 1) = -c;
      H(0, 2) = -sn * dm.x() + c * dm.y();
      H(1, 2) = -c * dm.x() - sn * dm.y();
      H(2, 2) = 1.0;
      const Vec3 z(tag_base.x(), tag_base.y(), yawOf(world_T_base.linear()));
      const double sxy = cfg.marker_sigma_xy_m + cfg.marker_sigma_xy_per_m * dist;
      const double syaw = (cfg.marker_sigma_yaw_deg + cfg.marker_sigma_yaw_per_m_deg * dist) * kRad;
      const Mat3 R = Vec3(sxy * sxy, sxy * sxy, syaw * syaw).asDiagonal();
      Vec3 res = z - h;
      res.z() = wrap(res.z());
      const Mat3 S = H * P * H.transpose() + R;
      const Mat3 Si = S.inverse();
      const double m2 = res.dot(Si * res);
      if (!(m2 <= cfg.marker_gate_chi2)) {
        ++counters.markers_jump;
        continue;
      }
      const Eigen::Matrix3d K = P * H.transpose() * Si;
      x = x + K * res;
      x.z() = wrap(x.z());
      const Mat3 IK = Mat3::Identity() - K * H;
      P = IK * P * IK.transpose() + K * R * K.transpose();  // Joseph form
      P = 0.5 * (P + P.transpose());
      ++counters.markers_accepted;
      source = "marker";
    }
  }

  Estimate estimate() const {
    Estimate e;
    Vec3 xp = x;
    Mat3 Pp = P;
    std::int64_t t = t_state;
    if (!odo.empty() && odo.back().utime > t_state && have_odo_ref) {
      predicted(odo.back().utime, xp, Pp);
      t = odo.back().utime;
    }
    e.utime = t == std::numeric_limits<std::int64_t>::min() ? 0 : t;
    e.x_m = xp.x();
    e.y_m = xp.y();
    e.yaw_rad = xp.z();
    e.pose = Eigen::Isometry3d::Identity();
    e.pose.translation() = Eigen::Vector3d(xp.x(), xp.y(), cfg.floor_z_m);
    e.pose.linear() = Eigen::AngleAxisd(xp.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    e.covariance.setZero();
    const int idx[3] = {0, 1, 5};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) e.covariance(idx[i], idx[j]) = Pp(i, j);
    e.covariance(2, 2) = cfg.fixed_sigma_z_m * cfg.fixed_sigma_z_m;
    e.covariance(3, 3) = e.covariance(4, 4) = std::pow(cfg.fixed_sigma_tilt_deg * kRad, 2);
    e.degenerate = degenerate;
    e.weak_direction = weak;
    e.source = (t != t_state && source != "init") ? "odometry" : source;
    e.icp_goodness = goodness;
    e.degeneracy_ratio = ratio;
    return e;
  }
};

Localizer::Localizer(const LocalizerConfig& cfg, std::vector<MapMarker> marker_map, const Eigen::Isometry3d& initial_pose)
    : impl_(std::make_unique<Impl>(cfg, std::move(marker_map), initial_pose)) {}
Localizer::~Localizer() = default;
Localizer::Localizer(Localizer&&) noexcept = default;
Localizer& Localizer::operator=(Localizer&&) noexcept = default;

void Localizer::addOdometry(const OdometrySample& odo) { impl_->addOdometry(odo); }
bool Localizer::addLidar(const sensors::RangeImage& scan) { return impl_->addLidar(scan); }
void Localizer::addMarkers(std::int64_t utime, const std::vector<MarkerObservation>& detections) {
  impl_->addMarkers(utime, detections);
}
Estimate Localizer::estimate() const { return impl_->estimate(); }
const Counters& Localizer::counters() const { return impl_->counters; }
std::vector<Eigen::Vector2f> Localizer::planarMap() const {
  std::vector<std::pair<std::uint64_t, Eigen::Vector2f>> v(impl_->map_cells.begin(), impl_->map_cells.end());
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector2f> out;
  out.reserve(v.size());
  for (const auto& p : v) out.push_back(p.second);
  return out;
}
void Localizer::seedPlanarMap(const std::vector<Eigen::Vector2f>& points) { impl_->seedPlanar(points); }
std::vector<Eigen::Vector3f> Localizer::mapPoints() const {
  std::vector<std::pair<std::uint64_t, Eigen::Vector3f>> v(impl_->cloud.begin(), impl_->cloud.end());
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector3f> out;
  out.reserve(v.size());
  for (const auto& p : v) out.push_back(p.second);
  return out;
}

}  // namespace ess::localization
