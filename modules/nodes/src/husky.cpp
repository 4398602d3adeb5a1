#include "ess/nodes/husky.hpp"
#include "ess/nodes/app.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"

#include "ess/io/fs.hpp"

#include <ess_msgs/controller_state_t.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <unistd.h>

namespace ess::nodes {

namespace {
constexpr const char* kStateHeader = "ess-husky-state 1";

/// The state file's content: the header, then one "key values" line each.
struct SavedState {
  long parent = 0;
  std::string launch;  // ESS_LAUNCH_ID of the writer ("" without ess-launch)
  std::int64_t utime = 0, seq = 0;
  BaseState base;
};

std::string format(const SavedState& s) {
  std::ostringstream o;
  o << std::setprecision(17) << kStateHeader << "\nparent " << s.parent << "\nlaunch " << (s.launch.empty() ? "-" : s.launch) << "\nutime " << s.utime << "\nseq " << s.seq
    << "\ngt " << s.base.gt_pose.x() << " " << s.base.gt_pose.y() << " " << s.base.gt_pose.z() << "\nodo " << s.base.odo_pose.x()
    << " " << s.base.odo_pose.y() << " " << s.base.odo_pose.z() << "\nwheels " << s.base.left_m << " " << s.base.right_m
    << "\ntime_s " << s.base.time_s << "\n";
  return o.str();
}

/// Empty when `text` is a complete, finite state; else why not.
std::string parse(const std::string& text, SavedState& s) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line != kStateHeader) return "not a state file";
  std::string key;
  int seen = 0;
  while (in >> key) {
    if (key == "parent") in >> s.parent;
    else if (key == "launch") {
      in >> s.launch;
      if (s.launch == "-") s.launch.clear();
      continue;  // not counted: files of before the launch ids have none
    }
    else if (key == "utime") in >> s.utime;
    else if (key == "seq") in >> s.seq;
    else if (key == "gt") in >> s.base.gt_pose.x() >> s.base.gt_pose.y() >> s.base.gt_pose.z();
    else if (key == "odo") in >> s.base.odo_pose.x() >> s.base.odo_pose.y() >> s.base.odo_pose.z();
    else if (key == "wheels") in >> s.base.left_m >> s.base.right_m;
    else if (key == "time_s") in >> s.base.time_s;
    else return "unknown key " + key;
    if (!in) return "bad value of " + key;
    ++seen;
  }
  if (seen != 7) return "incomplete";
  const double v[] = {s.base.gt_pose.x(), s.base.gt_pose.y(), s.base.gt_pose.z(), s.base.odo_pose.x(), s.base.odo_pose.y(),
                      s.base.odo_pose.z(), s.base.left_m, s.base.right_m, s.base.time_s};
  for (double x : v)
    if (!std::isfinite(x)) return "a value is not finite";
  if (s.utime < 0 || s.seq < 0 || s.base.time_s < 0) return "a negative time";
  return {};
}
}  // namespace

HuskySim::HuskySim(Bus& bus, const HuskyConfig& cfg, CollisionMap map)
    : bus_(bus), cfg_(cfg), time_(bus, [this](std::int64_t u, std::int64_t s) { onTick(u, s); }), arbiter_(cfg.teleop_priority_us) {
  resume(map);
  if (!base_) base_ = std::make_unique<DiffDriveBase>(cfg.base, std::move(map), cfg.start_pose);
  bus_.subscribe<ess_msgs::velocity_cmd_t>(msgs::kCmdVel, [this](const ess_msgs::velocity_cmd_t& m) {
    const auto c = bridge::fromLcm(m);
    if (!cmd_order_[c->source].accept(m.utime)) return;  // a late command is an old decision
    if (!arbiter_.accept(c->source, time_.started() ? time_.nowUs() : 0)) return;  // the operator has priority
    base_->command(c->v_mps, c->w_radps);
    last_cmd_us_ = time_.started() ? time_.nowUs() : 0;
    cmd_timeout_us_ = c->timeout_us > 0 ? c->timeout_us : cfg_.cmd_timeout_us;
    cmd_source_ = c->source;
  });
}

HuskySim::~HuskySim() {
  if (time_.started()) saveState();
}

void HuskySim::resume(const CollisionMap& map) {
  namespace fs = std::filesystem;
  if (cfg_.state_file.empty() || !fs::exists(cfg_.state_file)) return;
  SavedState s;
  std::string why;
  try {
    why = parse(io::readFile(cfg_.state_file), s);
    if (why.empty() && !sameLaunch(s.launch, s.parent)) why = "written under another launch (another run)";
    if (why.empty()) {
      base_ = std::make_unique<DiffDriveBase>(cfg_.base, map, s.base.gt_pose);  // throws when the pose collides
      base_->restore(s.base);
    }
  } catch (const std::exception& e) {
    why = e.what();
  }
  if (!why.empty()) {
    base_.reset();
    ess::log::warn(bus_.process(), ": not resuming from ", cfg_.state_file, ": ", why, "; starting afresh");
    return;
  }
  resumed_ = true;
  resume_utime_ = state_utime_ = s.utime;
  seq_ = s.seq;
  ess::log::info(bus_.process(), ": resumed from ", cfg_.state_file, " at (", s.base.gt_pose.x(), ", ", s.base.gt_pose.y(),
                 "), simulated time ", static_cast<double>(s.utime) * 1e-6, " s");
}

bool HuskySim::saveState(bool durable) {
  if (cfg_.state_file.empty()) return true;
  if (durable) last_save_wall_us_ = wallMicros();
  SavedState s;
  s.parent = static_cast<long>(::getppid());
  s.launch = launchId();
  s.utime = state_utime_;
  s.seq = seq_;
  s.base = base_->state();
  try {
    io::writeFileAtomic(cfg_.state_file, format(s), durable);
    return true;
  } catch (const std::exception& e) {
    ess::log::warn(bus_.process(), ": the state file was not written: ", e.what());
    return false;
  }
}

// The fault "block" (issue #16): an obstacle of the simulated hall, not of the twin, from its
// simulated time on (also after a respawn: placed again at the first tick).
void HuskySim::placeObstacles(std::int64_t utime) {
  if (!bus_.faults()) return;
  if (!obstacles_) {  // parsed once (this runs every tick)
    obstacles_ = bus_.faults()->config().obstacles();
    obstacle_placed_.assign(obstacles_->size(), false);
  }
  for (std::size_t k = 0; k < obstacles_->size(); ++k) {
    const auto& o = (*obstacles_)[k];
    if (obstacle_placed_[k] || static_cast<double>(utime) * 1e-6 < o.start_s) continue;
    obstacle_placed_[k] = true;
    const double h = 0.5 * o.size_m;
    const Eigen::Vector2d c(o.x_m, o.y_m);
    const std::string name = "obstacle " + std::to_string(k + 1) + " (fault block)";
    base_->addObstacle({c + Eigen::Vector2d(-h, -h), c + Eigen::Vector2d(h, -h), c + Eigen::Vector2d(h, h), c + Eigen::Vector2d(-h, h)},
                       name);
    char d[160];
    std::snprintf(d, sizeof d, "%s: %.2f m box at (%.2f, %.2f) in the husky's collision map", name.c_str(), o.size_m, o.x_m, o.y_m);
    bus_.faults()->worldEvent("obstacle", static_cast<double>(utime) * 1e-6, d);
    ess::log::warn(bus_.process(), ": ", d, " at simulated ", static_cast<double>(utime) * 1e-6, " s");
  }
}

void HuskySim::onTick(std::int64_t utime, std::int64_t step_us) {
  placeObstacles(utime);
  if (last_cmd_us_ >= 0 && utime - last_cmd_us_ > cmd_timeout_us_) {
    base_->command(0.0, 0.0);
    last_cmd_us_ = -1;
  }
  if (step_us > 0 && step_us < 10'000'000) base_->step(static_cast<double>(step_us) * 1e-6);
  const bool hit = base_->state().collided;
  if (hit && !was_collided_) {
    ++collisions_;
    ess::log::warn(bus_.process(), ": collision with ", base_->state().collision, " at (", base_->state().gt_pose.x(), ", ",
                   base_->state().gt_pose.y(), "): stopped");
    last_cmd_us_ = -1;
  }
  if (last_pub_us_ < 0 || utime - last_pub_us_ >= cfg_.publish_period_us || hit != was_collided_) publishState(utime);
  was_collided_ = hit;
  state_utime_ = utime;
  if (!cfg_.state_file.empty()) {
    const bool durable = wallMicros() - last_save_wall_us_ >= static_cast<std::int64_t>(cfg_.state_period_s * 1e6);
    if (durable || utime - last_save_utime_ >= static_cast<std::int64_t>(cfg_.state_sim_period_s * 1e6)) {
      saveState(durable);
      last_save_utime_ = utime;
    }
  }
}

void HuskySim::publishState(std::int64_t utime) {
  last_pub_us_ = utime;
  const BaseState& s = base_->state();
  bridge::PoseWithCov gt;
  gt.utime = utime;
  gt.child_frame = "base_link";
  gt.pose = bridge::fromPlanar(s.gt_pose.x(), s.gt_pose.y(), s.gt_pose.z());
  bus_.publish(msgs::kGroundTruthPose, bridge::toLcm(gt));

  bridge::WheelOdometry o;
  o.utime = utime;
  o.seq = seq_++;
  o.x_m = s.odo_pose.x();
  o.y_m = s.odo_pose.y();
  o.yaw_rad = s.odo_pose.z();
  o.v_mps = s.v_mps;
  o.w_radps = s.w_radps;
  o.left_m = s.left_m;
  o.right_m = s.right_m;
  // Drift grows with the time driven: sigma^2 per second as configured.
  const double t = s.time_s;
  o.covariance(0, 0) = o.covariance(1, 1) = cfg_.base.odo_xy_std_mps * cfg_.base.odo_xy_std_mps * t;
  o.covariance(2, 2) = cfg_.base.odo_yaw_std_radps * cfg_.base.odo_yaw_std_radps * t;
  bus_.publish(msgs::kOdometry, bridge::toLcm(o));

  ess_msgs::controller_state_t c;
  c.version = c.kVersion;
  c.utime = utime;
  c.mode = last_cmd_us_ >= 0 ? (cmd_source_ == "teleop" ? c.MODE_TELEOP : c.MODE_AUTO) : c.MODE_IDLE;
  c.estop = false;
  c.collided = s.collided;
  c.moving = base_->moving();
  c.v_mps = s.v_mps;
  c.w_radps = s.w_radps;
  c.detail = s.collided ? "collision with " + s.collision : "";
  bus_.publish(msgs::kBaseState, c);
}

}  // namespace ess::nodes
