#include "ess/nodes/nav.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace ess::nodes {

using S = ess_msgs::nav_status_t;

void NavConfig::checkValid() const {
  grid.checkValid();
  planner.checkValid();
  reactive.checkValid();
  progress.checkValid();
  assist.checkValid();
  if (!(map_x_max_m > map_x_min_m) || !(map_y_max_m > map_y_min_m)) throw std::invalid_argument("nav: empty map extent");
  if (stale_pose_us <= 0 || control_period_us <= 0 || replan_period_us <= 0 || cmd_timeout_us <= 0)
    throw std::invalid_argument("nav: the periods and timeouts must be > 0");
  if (!(approach_timeout_s > 0)) throw std::invalid_argument("nav: approach_timeout_s must be > 0");
  if (!(goal_timeout_s > 0) || !(default_tolerance_m > 0) || !(status_period_s > 0)) throw std::invalid_argument("nav: goal_timeout_s, default_tolerance_m, status_period_s must be > 0");
}

namespace {
NavConfig checked(NavConfig c) {
  c.checkValid();
  return c;
}
/// The assist's rectangle is the reactive navigation's (its margin included).
navigation::AssistConfig assistOf(const NavConfig& c) {
  auto a = c.assist;
  a.half_length_m = c.reactive.footprint_length_m / 2;
  a.half_width_m = c.reactive.footprint_width_m / 2 + c.reactive.footprint_margin_m;
  return a;
}
std::string fmt(double v) {
  std::ostringstream o;
  o.precision(3);
  o << v;
  return o.str();
}
}  // namespace

NavNode::NavNode(Bus& bus, NavConfig cfg, WallTime::NowFn wall_now)
    : bus_(bus),
      cfg_(checked(std::move(cfg))),
      time_(makeNodeTime(bus, cfg_.clock, [this](std::int64_t u, std::int64_t) { onTick(u); }, std::move(wall_now))),
      grid_(cfg_.map_x_min_m, cfg_.map_x_max_m, cfg_.map_y_min_m, cfg_.map_y_max_m, cfg_.grid.resolution_m),
      planner_(cfg_.planner),
      follower_(cfg_.reactive),
      progress_(cfg_.progress),
      assist_(assistOf(cfg_)) {
  bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [this](const ess_msgs::pose_cov_t& m) {
    const auto p = bridge::fromLcm(m);
    if (!p || !pose_order_.accept(p->utime)) return;  // a late pose would steer by the past
    pose_ = p->pose;
    pose_rx_us_ = time_->started() ? time_->nowUs() : 0;
    match_.addPose(p->utime, p->pose);
    match_.drain([this](const ess_msgs::lidar_scan_t& s, const Eigen::Isometry3d& base) { placeScan(s, base); });
  });
  bus_.subscribe<ess_msgs::controller_state_t>(msgs::kBaseState, [this](const ess_msgs::controller_state_t& m) {
    if (!base_order_.accept(m.utime)) return;
    v_ = m.v_mps;
    w_ = m.w_radps;
  });
  bus_.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [this](const ess_msgs::lidar_scan_t& m) {
    match_.addScan(m);
    match_.drain([this](const ess_msgs::lidar_scan_t& s, const Eigen::Isometry3d& base) { placeScan(s, base); });
  });
  bus_.subscribe<ess_msgs::nav_goal_t>(msgs::kNavGoal, [this](const ess_msgs::nav_goal_t& g) { onGoal(g); });
  bus_.subscribe<ess_msgs::nav_command_t>(msgs::kNavCommand, [this](const ess_msgs::nav_command_t& c) {
    if (c.command == ess_msgs::nav_command_t::CLEAR_MAP) {
      grid_.clear();
      planner_.setMap(grid_);
      ess::log::info(bus_.process(), ": the map was cleared (", ess::log::sanitize(c.requester, 40), ")");
      return;
    }
    if (goal_ && (c.goal_id < 0 || c.goal_id == goal_->id)) {
      ess::log::info(bus_.process(), ": goal ", goal_->id, " cancelled (", ess::log::sanitize(c.requester, 40), ")");
      finish(S::CANCELLED, S::REASON_NONE, "cancelled");
    }
  });
}

NavNode::~NavNode() = default;

double NavNode::nowS() const { return static_cast<double>(time_->nowUs()) * 1e-6; }

bool NavNode::poseFresh() const { return pose_ && pose_rx_us_ >= 0 && time_->nowUs() - pose_rx_us_ <= cfg_.stale_pose_us; }

void NavNode::placeScan(const ess_msgs::lidar_scan_t& m, const Eigen::Isometry3d& base) {
  // Points are placed with the localization's pose of the sweep's time only, never with the
  // scan's sensor_position.
  const auto img = bridge::fromLcm(m);
  if (!img) return;
  const Eigen::Isometry3d sensor = base * Eigen::Translation3d(0, 0, cfg_.lidar_height_m);
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(img->range_m.size());
  const Eigen::Matrix3f R = sensor.rotation().cast<float>();
  const Eigen::Vector3f t = sensor.translation().cast<float>();
  for (int r = 0; r < img->rows; ++r)
    for (int c = 0; c < img->cols; ++c) {
      const float d = img->range_m[static_cast<std::size_t>(r) * img->cols + c];
      if (!(d > 0)) continue;
      pts.push_back(R * (img->direction(r, c) * d) + t);
    }
  const auto local = navigation::localTraversability(grid_, pts, sensor.translation().head<2>(), cfg_.grid);
  planner_.mapChanged(navigation::merge(grid_, local));
  ++scans_used_;
}

void NavNode::publishStatus(std::int64_t goal_id, std::int8_t state, std::int8_t reason, const std::string& msg, double dist,
                            const std::optional<Eigen::Vector2d>& checkpoint) {
  S s;
  s.version = S::kVersion;
  s.utime = time_->nowUs();
  s.goal_id = goal_id;
  s.state = state;
  s.reason = reason;
  s.distance_remaining_m = std::isfinite(dist) ? dist : 0.0;
  s.has_checkpoint = checkpoint.has_value();
  s.checkpoint_x_m = checkpoint ? checkpoint->x() : 0.0;
  s.checkpoint_y_m = checkpoint ? checkpoint->y() : 0.0;
  s.message = msg;
  bus_.publish(msgs::kNavStatus, s);
}

void NavNode::sendCmd(double v, double w) {
  bridge::VelocityCommand c;
  c.utime = time_->nowUs();
  c.source = "nav";
  c.v_mps = v;
  c.w_radps = w;
  c.timeout_us = cfg_.cmd_timeout_us;
  bus_.publish(msgs::kCmdVel, bridge::toLcm(c));
  ++commands_;
}

void NavNode::finish(std::int8_t state, std::int8_t reason, const std::string& msg) {
  if (!goal_) return;
  const auto id = goal_->id;
  const Eigen::Vector2d here = pose_ ? Eigen::Vector2d(pose_->translation().head<2>()) : goal_->xy;
  const double dist = (goal_->xy - here).norm();
  std::optional<Eigen::Vector2d> cp;
  if (state == S::FAILED) cp = progress_.checkpoint(here, cfg_.progress.checkpoint_spacing_m);
  follower_.cancel();
  goal_.reset();
  sendCmd(0, 0);  // a safe stop whatever the outcome
  publishStatus(id, state, reason, msg, dist, cp);
  if (state == S::FAILED) ess::log::warn(bus_.process(), ": goal ", id, " FAILED: ", msg);
  else ess::log::info(bus_.process(), ": goal ", id, " ", state == S::REACHED ? "REACHED" : "ended", ": ", msg);
}

void NavNode::onGoal(const ess_msgs::nav_goal_t& g) {
  auto refuse = [&](std::int8_t reason, const std::string& why) {
    ess::log::warn(bus_.process(), ": goal ", g.goal_id, " refused: ", why);
    publishStatus(g.goal_id, S::FAILED, reason, why, 0.0);
  };
  if (goal_) {
    if (g.goal_id == goal_->id) return;  // a repeated goal: it is being driven to
    return refuse(S::REASON_BUSY, "goal " + std::to_string(goal_->id) + " is active (cancel it first)");
  }
  const Eigen::Vector2d xy(g.x_m, g.y_m);
  if (!grid_.inside(xy)) return refuse(S::REASON_OUTSIDE_MAP, "(" + fmt(g.x_m) + ", " + fmt(g.y_m) + ") is outside the map");
  if (!poseFresh()) return refuse(S::REASON_STALE_POSE, "no fresh LOCALIZATION_POSE: not moving on stale data");
  if (scans_used_ < static_cast<std::size_t>(cfg_.min_map_sweeps)) {
    ess::log::info(bus_.process(), ": goal ", g.goal_id, ": the map holds ", scans_used_, " sweeps (", cfg_.min_map_sweeps,
                   " needed to judge a goal): not judged yet, it comes again");
    return;
  }
  const Eigen::Vector2d here = pose_->translation().head<2>();
  const auto plan = planner_.plan(grid_, here, xy);
  if (plan.status == navigation::PlanStatus::GoalBlocked) return refuse(S::REASON_IN_OBSTACLE, "(" + fmt(g.x_m) + ", " + fmt(g.y_m) + ") is inside an obstacle");
  if (plan.status == navigation::PlanStatus::GoalOutside) return refuse(S::REASON_OUTSIDE_MAP, plan.reason);
  if (!plan.ok()) return refuse(S::REASON_UNREACHABLE, std::string("unreachable: ") + plan.reason);
  Goal goal;
  goal.id = g.goal_id;
  goal.xy = xy;
  goal.tolerance_m = g.tolerance_m > 0 ? g.tolerance_m : cfg_.default_tolerance_m;
  goal.start_s = nowS();
  goal_ = goal;
  setPath(plan.path, nowS());
  progress_.reset(nowS(), here, (xy - here).norm());
  next_control_us_ = time_->nowUs();
  next_replan_us_ = time_->nowUs() + cfg_.replan_period_us;
  next_status_us_ = time_->nowUs() + static_cast<std::int64_t>(cfg_.status_period_s * 1e6);
  holding_ = false;
  ess::log::info(bus_.process(), ": goal ", g.goal_id, " ACTIVE: (", fmt(g.x_m), ", ", fmt(g.y_m), "), path ", fmt(plan.length_m), " m (map of ", scans_used_, " sweeps, ", match_.dropped(), " dropped)");
  publishStatus(g.goal_id, S::ACTIVE, S::REASON_NONE, "accepted: path " + fmt(plan.length_m) + " m", plan.length_m);
}

bool NavNode::pathBlocked() const {
  const double r = cfg_.planner.robot_radius_m;
  const Eigen::Vector2d here = pose_->translation().head<2>();
  for (const auto& p : path_) {
    if ((p - here).norm() < r + grid_.resolution()) continue;  // where the robot stands now
    const int i0 = grid_.ix(p.x()), j0 = grid_.iy(p.y());
    const int k = static_cast<int>(std::ceil(r / grid_.resolution()));
    for (int j = j0 - k; j <= j0 + k; ++j)
      for (int i = i0 - k; i <= i0 + k; ++i) {
        if (i < 0 || j < 0 || i >= grid_.nx() || j >= grid_.ny()) continue;
        if (grid_.at(i, j) == navigation::Cell::Obstacle && (grid_.centre(i, j) - p).norm() < r) return true;
      }
  }
  return false;
}

void NavNode::setPath(std::vector<Eigen::Vector2d> path, double t) {
  path_ = std::move(path);
  to_go_.assign(path_.size(), 0.0);
  for (std::size_t k = path_.size(); k-- > 1;) to_go_[k - 1] = to_go_[k] + (path_[k] - path_[k - 1]).norm();
  follower_.follow(path_, goal_->tolerance_m);
  assist_.reset();
  best_to_go_ = to_go_.empty() ? 0.0 : to_go_.front();
  best_to_go_s_ = t;
}

double NavNode::distanceToGo(const Eigen::Vector2d& xy) const {
  if (path_.empty()) return goal_ ? (goal_->xy - xy).norm() : 0.0;
  std::size_t near = 0;
  double d_near = 1e18;
  for (std::size_t k = 0; k < path_.size(); ++k) {
    const double d = (path_[k] - xy).squaredNorm();
    if (d <= d_near) {  // ties: the point farther along
      d_near = d;
      near = k;
    }
  }
  return std::sqrt(d_near) + to_go_[near];
}

Eigen::Vector2d NavNode::aim(const Eigen::Vector2d& here) const {
  // MRPT's current waypoint, or the next one when it is about reached.
  const auto& wps = follower_.waypoints();
  const int k = follower_.currentWaypoint();
  for (int i = std::max(k, 0); k >= 0 && i < static_cast<int>(wps.size()); ++i)
    if ((wps[static_cast<std::size_t>(i)] - here).norm() > 0.5 || i + 1 == static_cast<int>(wps.size())) return wps[static_cast<std::size_t>(i)];
  return goal_->xy;
}

void NavNode::onTick(std::int64_t utime) {
  bus_.work().handled++;
  if (!goal_ || utime < next_control_us_) return;
  next_control_us_ = utime + cfg_.control_period_us;
  const double t = nowS();
  if (!poseFresh()) {
    // Never motion on stale data: hold still, say why, go on once the pose is back.
    sendCmd(0, 0);
    if (!holding_) {
      holding_ = true;
      ess::log::warn(bus_.process(), ": no LOCALIZATION_POSE for ", fmt(cfg_.stale_pose_us * 1e-6), " s: stopped, goal ", goal_->id, " holds");
      publishStatus(goal_->id, S::ACTIVE, S::REASON_STALE_POSE, "holding: stale pose (no LOCALIZATION_POSE for " + fmt(cfg_.stale_pose_us * 1e-6) + " s)", 0.0);
    }
    progress_.reset(t, pose_ ? Eigen::Vector2d(pose_->translation().head<2>()) : goal_->xy, 1e9);
    best_to_go_s_ = t;
    return;
  }
  if (holding_) {
    holding_ = false;
    ess::log::info(bus_.process(), ": LOCALIZATION_POSE is back: goal ", goal_->id, " goes on");
  }
  const Eigen::Vector3d p = bridge::toPlanar(*pose_);
  const Eigen::Vector2d here = p.head<2>();
  const double dist = (goal_->xy - here).norm();
  if (dist <= goal_->tolerance_m) return finish(S::REACHED, S::REASON_NONE, "reached within " + fmt(dist) + " m");
  if (t - goal_->start_s > cfg_.goal_timeout_s) return finish(S::FAILED, S::REASON_TIMEOUT, "timeout: not reached in " + fmt(cfg_.goal_timeout_s) + " s");
  if (utime >= next_replan_us_) {
    next_replan_us_ = utime + cfg_.replan_period_us;
    if (pathBlocked()) {
      const auto plan = planner_.plan(grid_, here, goal_->xy);
      if (plan.status == navigation::PlanStatus::GoalBlocked)
        return finish(S::FAILED, S::REASON_BLOCKED, "blocked: the goal is inside an obstacle now");
      if (!plan.ok()) return finish(S::FAILED, S::REASON_BLOCKED, std::string("blocked: the path is blocked and ") + plan.reason);
      setPath(plan.path, t);
      ess::log::info(bus_.process(), ": goal ", goal_->id, ": the path was blocked, replanned (", fmt(plan.length_m), " m)");
    }
  }
  navigation::ReactiveInput in;
  in.time_s = t;
  in.pose = p;
  in.v_mps = v_;
  in.w_radps = w_;
  navigation::obstaclesAround(grid_, p, cfg_.reactive.ref_distance_m, obstacles_);
  in.obstacles.swap(obstacles_);
  struct GiveBack {  // the storage goes back to obstacles_ for the next step, whatever the return
    std::vector<Eigen::Vector2f>& a;
    std::vector<Eigen::Vector2f>& b;
    ~GiveBack() { a.swap(b); }
  } give_back{in.obstacles, obstacles_};
  auto out = follower_.step(in);
  if (out.state == navigation::ReactiveState::Reached && dist > goal_->tolerance_m) {
    // MRPT stopped short of the goal (its last waypoint is judged on its own estimate): go on.
    follower_.follow({here, goal_->xy}, goal_->tolerance_m);
    out = follower_.step(in);
  }
  if (out.state == navigation::ReactiveState::Failed) {
    const auto plan = planner_.plan(grid_, here, goal_->xy);
    if (!plan.ok()) return finish(S::FAILED, S::REASON_BLOCKED, "blocked: " + out.error + "; " + plan.reason);
    setPath(plan.path, t);
    out.v_mps = out.w_radps = 0;
  }
  // What MRPT's forward PTGs cannot do: turn on the spot toward a waypoint far off the heading,
  // back up when boxed in (see navigation/assist.hpp).
  const auto mode_before = assist_.mode();
  const auto cmd = assist_.step(t, p, aim(here), in.obstacles, out.v_mps, out.w_radps, goal_->xy);
  if (cmd.mode != mode_before && cmd.mode == navigation::AssistMode::BackingUp)
    ess::log::info(bus_.process(), ": goal ", goal_->id, ": no room to turn, backing up (", assist_.backups(), " of ", cfg_.assist.max_backups, ")");
  if (cmd.mode != navigation::AssistMode::Mrpt) progress_.reset(t, here, dist);  // turning or backing up is progress (both end)
  out.v_mps = cmd.v_mps;
  out.w_radps = cmd.w_radps;
  const double to_go = distanceToGo(here);
  if (to_go < best_to_go_ - cfg_.progress.progress_m) {
    best_to_go_ = to_go;
    best_to_go_s_ = t;
  } else if (t - best_to_go_s_ > cfg_.approach_timeout_s) {
    return finish(S::FAILED, S::REASON_STUCK, "stuck: not closer along the path for " + fmt(cfg_.approach_timeout_s) + " s (" + fmt(to_go) + " m to go)");
  }
  sendCmd(out.v_mps, out.w_radps);
  // The goal wants motion: no progress counts whether MRPT commands motion or finds none.
  if (progress_.update(t, here, dist, std::max(std::abs(out.v_mps), 1.0), out.w_radps))
    return finish(S::FAILED, S::REASON_STUCK, "stuck: no progress for " + fmt(cfg_.progress.stuck_time_s) + " s while driving");
  if (utime >= next_status_us_) {
    next_status_us_ = utime + static_cast<std::int64_t>(cfg_.status_period_s * 1e6);
    publishStatus(goal_->id, S::ACTIVE, S::REASON_NONE, "driving", dist);
  }
}

}  // namespace ess::nodes
