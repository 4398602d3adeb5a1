#include "ess/nodes/naex_node.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/common/log.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace ess::nodes {

using S = ess_msgs::nav_status_t;

void NaexConfig::checkValid() const {
  explorer.checkValid();
  grid.checkValid();
  planner.checkValid();
  clock.checkValid();
  if (!(map_x_max_m > map_x_min_m) || !(map_y_max_m > map_y_min_m)) throw std::invalid_argument("naex: empty map extent");
  if (!(map_voxel_m > 0) || !(map_min_range_m >= 0) || !(map_max_range_m > map_min_range_m))
    throw std::invalid_argument("naex: map_voxel_m > 0 and 0 <= map_min_range_m < map_max_range_m");
  if (map_every_n < 1 || !(step_period_s > 0) || pose_max_gap_us <= 0)
    throw std::invalid_argument("naex: map_every_n >= 1, step_period_s > 0, pose_max_gap_us > 0");
}

namespace {
NaexConfig checked(NaexConfig c) {
  // The cells the robot can reach: the navigation planner's forbidden margin.
  c.explorer.frontier.margin_m = c.planner.robot_radius_m + c.planner.extra_margin_m + 0.5 * c.grid.resolution_m;
  c.checkValid();
  return c;
}
}  // namespace

std::vector<std::string> NaexNode::channels() {
  return {msgs::kLocalizationPose, msgs::kLidarScan, msgs::kNavStatus};
}

NaexNode::NaexNode(Bus& bus, NaexConfig cfg, const Eigen::Vector2d& start_xy, WallTime::NowFn wall_now)
    : bus_(bus),
      cfg_(checked(std::move(cfg))),
      time_(makeNodeTime(bus, cfg_.clock, [this](std::int64_t u, std::int64_t) { onTick(u); }, std::move(wall_now))),
      explorer_(cfg_.explorer, start_xy),
      map_(cfg_.map_voxel_m),
      grid_(cfg_.map_x_min_m, cfg_.map_x_max_m, cfg_.map_y_min_m, cfg_.map_y_max_m, cfg_.grid.resolution_m),
      planner_(cfg_.planner),
      match_(cfg_.pose_max_gap_us) {
  planner_.setMap(grid_);
  bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [this](const ess_msgs::pose_cov_t& m) {
    const auto p = bridge::fromLcm(m);
    if (!p) return;
    match_.addPose(p->utime, p->pose);
    traj_.push_back({static_cast<double>(p->utime) * 1e-6, p->pose});
    explorer_.pose(static_cast<double>(p->utime) * 1e-6, p->pose.translation().head<2>());
    match_.drain([this](const ess_msgs::lidar_scan_t& s, const Eigen::Isometry3d& base) { place(s, base); });
  });
  // Each scan with the pose of its own time (ScanPoseMatch).
  bus_.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [this](const ess_msgs::lidar_scan_t& m) {
    match_.addScan(m);
    match_.drain([this](const ess_msgs::lidar_scan_t& s, const Eigen::Isometry3d& base) { place(s, base); });
  });
  bus_.subscribe<S>(msgs::kNavStatus, [this](const S& s) { onStatus(s); });
}

void NaexNode::place(const ess_msgs::lidar_scan_t& m, const Eigen::Isometry3d& base) {
  const auto img = bridge::fromLcm(m);
  if (!img) {
    ++dropped_;
    return;
  }
  // The localization pose and the mount: never the message's sensor_position.
  const Eigen::Isometry3d sensor = base * Eigen::Translation3d(0, 0, cfg_.lidar_height_m);
  const Eigen::Matrix3f R = sensor.rotation().cast<float>();
  const Eigen::Vector3f t = sensor.translation().cast<float>();
  const bool to_map = placed_ % static_cast<std::size_t>(cfg_.map_every_n) == 0;
  // The rays' directions, kept while the scan layout stays (sin and cos per ray were a tenth of
  // the run's time).
  if (dirs_rows_ != img->rows || dirs_cols_ != img->cols || dirs_az0_ != img->azimuth0_rad || dirs_el_ != img->elevation_rad) {
    dirs_rows_ = img->rows;
    dirs_cols_ = img->cols;
    dirs_az0_ = img->azimuth0_rad;
    dirs_el_ = img->elevation_rad;
    dirs_.resize(static_cast<std::size_t>(img->rows) * img->cols);
    for (int r = 0; r < img->rows; ++r)
      for (int c = 0; c < img->cols; ++c) dirs_[static_cast<std::size_t>(r) * img->cols + c] = img->direction(r, c);
  }
  std::vector<Eigen::Vector3f> pts, to_map_pts;
  pts.reserve(img->range_m.size());
  if (to_map) to_map_pts.reserve(img->range_m.size());
  const float r0 = static_cast<float>(cfg_.map_min_range_m), r1 = static_cast<float>(cfg_.map_max_range_m);
  const float zmin = static_cast<float>(cfg_.map_min_z_m);
  // Per column: the nearest obstacle return (above the floor band, below max_obstacle_z_m) and the
  // farthest floor return nearer than it, as horizontal distances with their directions.
  const float floor_z = static_cast<float>(cfg_.grid.floor_z_m), band = static_cast<float>(cfg_.grid.max_step_m);
  const float top = floor_z + static_cast<float>(cfg_.grid.max_obstacle_z_m), reach = static_cast<float>(cfg_.grid.max_range_m);
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> obstacle(static_cast<std::size_t>(img->cols), inf), floor_far(static_cast<std::size_t>(img->cols), 0.f);
  std::vector<Eigen::Vector2f> dir(static_cast<std::size_t>(img->cols), Eigen::Vector2f::Zero());
  const Eigen::Vector2f s2 = t.head<2>();
  for (int r = 0; r < img->rows; ++r)
    for (int c = 0; c < img->cols; ++c) {
      const float d = img->range_m[static_cast<std::size_t>(r) * img->cols + c];
      if (!(d > 0)) continue;
      const Eigen::Vector3f p = R * (dirs_[static_cast<std::size_t>(r) * img->cols + c] * d) + t;
      pts.push_back(p);
      if (to_map && d >= r0 && d <= r1 && p.z() >= zmin) to_map_pts.push_back(p);
      if (!cfg_.fill_free_columns) continue;
      const Eigen::Vector2f h = p.head<2>() - s2;
      const float hd = h.norm();
      if (!(hd > 1e-3f)) continue;
      const auto k = static_cast<std::size_t>(c);
      if (std::abs(p.z() - floor_z) <= band) {
        if (hd > floor_far[k]) floor_far[k] = hd, dir[k] = h / hd;
      } else if (p.z() <= top && hd < obstacle[k]) {
        obstacle[k] = hd;
        if (floor_far[k] == 0.f) dir[k] = h / hd;
      }
    }
  if (to_map) map_.add(to_map_pts);
  auto local = navigation::localTraversability(grid_, pts, sensor.translation().head<2>(), cfg_.grid);
  planner_.mapChanged(navigation::merge(grid_, local));
  if (cfg_.fill_free_columns) {
    // The cells a column's rays passed over at floor level, up to its nearest obstacle (else its
    // farthest floor return), within the local grid's range: Unknown -> Free (never over an
    // obstacle): the floor between the LiDAR's rings, and under the robot.
    const double res = grid_.resolution();
    navigation::CellWindow changed;
    for (std::size_t k = 0; k < obstacle.size(); ++k) {
      float to = std::isfinite(obstacle[k]) ? obstacle[k] - static_cast<float>(res) : floor_far[k];
      if (std::isfinite(obstacle[k]) && floor_far[k] == 0.f && obstacle[k] > reach) to = 0.f;  // nothing seen near
      to = std::min(to, reach);
      if (!(to > 0.f) || dir[k].isZero()) continue;
      const int n = static_cast<int>(to / (0.5 * res));
      for (int i = 0; i <= n; ++i) {
        const Eigen::Vector2d q = (s2 + dir[k] * static_cast<float>(i * 0.5 * res)).cast<double>();
        if (!grid_.inside(q)) break;
        const int a = grid_.ix(q.x()), b = grid_.iy(q.y());
        if (grid_.at(a, b) == navigation::Cell::Obstacle) break;
        if (grid_.at(a, b) == navigation::Cell::Unknown) {
          grid_.set(a, b, navigation::Cell::Free);
          changed.add(a, b);
        }
      }
    }
    if (!changed.empty()) planner_.mapChanged(changed);
  }
  ++placed_;
}

void NaexNode::onStatus(const S& s) {
  if (s.goal_id != goal_id_ || !explorer_.goalActive()) return;
  std::optional<Eigen::Vector2d> cp;
  if (s.has_checkpoint) cp = Eigen::Vector2d(s.checkpoint_x_m, s.checkpoint_y_m);
  switch (s.state) {
    case S::REACHED: explorer_.goalEnded(naex::GoalOutcome::Reached); break;
    case S::CANCELLED: explorer_.goalEnded(naex::GoalOutcome::Cancelled); break;
    case S::FAILED:
      explorer_.goalEnded(s.reason == S::REASON_STUCK ? naex::GoalOutcome::Stuck : naex::GoalOutcome::Failed, cp, s.message);
      break;
    default: return;
  }
  next_step_us_ = time_->nowUs();  // decide at the next tick
}

void NaexNode::onTick(std::int64_t utime) {
  if (reverse_until_us_ >= 0) {
    // Backing up in reverse (ess-nav is idle after a FAILED goal): straight back, then a stop.
    const bool on = utime < reverse_until_us_;
    if (on && utime < next_cmd_us_) return;
    bridge::VelocityCommand c;
    c.utime = utime;
    c.source = "naex";
    c.v_mps = on ? -reverse_mps_ : 0.0;
    c.w_radps = 0;
    c.timeout_us = 300000;
    bus_.publish(msgs::kCmdVel, bridge::toLcm(c));
    next_cmd_us_ = utime + 100000;
    if (on) return;
    reverse_until_us_ = -1;
    next_step_us_ = utime;
  }
  if (next_step_us_ >= 0 && utime < next_step_us_) return;
  next_step_us_ = utime + static_cast<std::int64_t>(cfg_.step_period_s * 1e6);
  if (done()) return;
  planner_.refresh(grid_);
  const auto a = explorer_.step(static_cast<double>(utime) * 1e-6, grid_, planner_.field());
  if (a.kind == naex::Action::SendGoal) {
    ess_msgs::nav_goal_t g;
    g.version = g.kVersion;
    g.utime = utime;
    g.goal_id = ++goal_id_;
    g.x_m = a.xy.x();
    g.y_m = a.xy.y();
    g.yaw_rad = 0;
    g.use_yaw = false;
    g.tolerance_m = a.tolerance_m;
    ess::log::info(bus_.process(), ": goal ", goal_id_, " (", a.xy.x(), ", ", a.xy.y(), ") ", naex::toString(explorer_.phase()), ": ", a.why);
    bus_.publish(msgs::kNavGoal, g);
  } else if (a.kind == naex::Action::Reverse) {
    ess::log::info(bus_.process(), ": ", a.why, " for ", a.seconds, " s at ", a.speed_mps, " m/s");
    reverse_until_us_ = utime + static_cast<std::int64_t>(a.seconds * 1e6);
    reverse_mps_ = a.speed_mps;
    next_cmd_us_ = utime;
    onTick(utime);
  } else if (a.kind == naex::Action::Cancel) {
    ess_msgs::nav_command_t c;
    c.version = c.kVersion;
    c.utime = utime;
    c.command = c.CANCEL;
    c.goal_id = goal_id_;
    c.requester = "naex";
    ess::log::info(bus_.process(), ": cancel goal ", goal_id_, ": ", a.why);
    bus_.publish(msgs::kNavCommand, c);
  }
}

}  // namespace ess::nodes
