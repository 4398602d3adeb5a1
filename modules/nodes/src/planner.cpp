#include "ess/nodes/planner.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/common/bytes.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/pipeline/pictures.hpp"
#include "ess/world/projection.hpp"

#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/next_sp_request_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_request_t.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace ess::nodes {

using mission::Action;
using Kind = mission::Action::Kind;
using Reply = ess_msgs::next_sp_reply_t;
using MS = ess_msgs::mission_state_t;

void PlannerConfig::checkValid() const {
  if (point_stride < 1) throw std::invalid_argument("planner: point_stride must be >= 1");
  if (pose_max_gap_us <= 0 || max_pending_scans < 1) throw std::invalid_argument("planner: pose_max_gap_ms and max_pending_scans must be > 0");
  if (state_every_sweeps < 0) throw std::invalid_argument("planner: state_every_sweeps must be >= 0");
  if (!(sp_tolerance_m > 0) || !(trail_spacing_m > 0) || !(lidar_spacing_m >= 0))
    throw std::invalid_argument("planner: sp_tolerance_m and trail_spacing_m must be > 0, lidar_spacing_m >= 0");
}

namespace {

PlannerConfig checked(PlannerConfig c) {
  c.checkValid();
  return c;
}

mission::MissionCore::Stopwatch steadyOr(mission::MissionCore::Stopwatch s) {
  if (s) return s;
  const auto t0 = std::chrono::steady_clock::now();
  return [t0] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
}

bool startsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

std::string metres(double d) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f m", d);
  return b;
}

}  // namespace

PlannerNode::PlannerNode(Bus& bus, PlannerConfig cfg, const raycast::StateGrid& prior, const Eigen::Vector2d& start_xy,
                         const mission::MissionConfig& mission, std::string run_dir, Stopwatch stopwatch)
    : bus_(bus),
      cfg_(checked(std::move(cfg))),
      run_dir_(std::move(run_dir)),
      stopwatch_(steadyOr(std::move(stopwatch))),
      core_(prior, start_xy, mission, stopwatch_),
      band_z_min_m_(mission.nbs.band_z_min_m),
      band_z_max_m_(mission.nbs.band_z_max_m),
      sweeps_(cfg_.pose_max_gap_us, cfg_.max_pending_scans),
      time_(bus, {}) {
  if (!run_dir_.empty()) std::filesystem::create_directories(run_dir_);
  bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [this](const ess_msgs::pose_cov_t& m) { onPose(m); });
  bus_.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [this](const ess_msgs::lidar_scan_t& m) { onScan(m); });
  bus_.subscribe<ess_msgs::mission_state_t>(msgs::kMissionState, [this](const ess_msgs::mission_state_t& m) { onMissionState(m); });
  bus_.subscribe<ess_msgs::scan_request_t>(msgs::kScanRequest, [this](const ess_msgs::scan_request_t& m) {
    scanEvent(m.utime, "SCAN_REQUEST " + std::to_string(m.request_id));
  });
  bus_.subscribe<ess_msgs::nav_goal_t>(msgs::kNavGoal, [this](const ess_msgs::nav_goal_t& g) {
    // The controller drives to the SP of the last reply: it got it (a new request is a new one).
    if (last_reply_ && last_reply_->status == Reply::GO && std::abs(g.x_m - last_reply_->x_m) < 1e-6 &&
        std::abs(g.y_m - last_reply_->y_m) < 1e-6)
      reply_acted_ = true;
  });
  bus_.subscribe<ess_msgs::next_sp_request_t>(msgs::kNextSpRequest, [this](const ess_msgs::next_sp_request_t& r) { onRequest(r); });
  ess::log::info(bus_.process(), ": ", core_.pkPlan().size(), " PK SPs planned from the prior; start (", start_xy.x(), ", ",
                 start_xy.y(), ")");
  const std::string state = run_dir_.empty() ? "" : run_dir_ + "/planner.state";
  if (!state.empty() && std::filesystem::exists(state)) {
    try {
      restore(io::readFile(state));
      resumed_ = true;
      ess::log::info(bus_.process(), ": resumed from ", state, ": ", core_.scans().size(), " scans, ", core_.skipped().size(),
                     " SPs skipped, path ", core_.pathLength(), " m, ", replies_.size(), " replies sent",
                     finished_ ? ", finished" : "");
    } catch (const std::exception& e) {
      ess::log::warn(bus_.process(), ": not resuming from ", state, ": ", e.what(), "; the mission starts from the prior");
    }
  }
  save();
}

std::vector<std::string> PlannerNode::channels() {
  return {msgs::kLocalizationPose, msgs::kLidarScan, msgs::kMissionState, msgs::kScanRequest, msgs::kNavGoal, msgs::kNextSpRequest,
          msgs::kSimClock};
}

// ---- Poses and sweeps ----

void PlannerNode::onPose(const ess_msgs::pose_cov_t& m) {
  const auto p = bridge::fromLcm(m);
  if (!p) return;
  if (!sweeps_.addPose(p->utime, p->pose)) return;  // repeated or older
  ++n_.poses;
  latest_ = {p->utime, p->pose};
  const Eigen::Vector2d xy = p->pose.translation().head<2>();
  if (trail_.empty() || (xy - trail_.back()).norm() >= cfg_.trail_spacing_m) trail_.push_back(xy);
  placePending();
}

void PlannerNode::onScan(const ess_msgs::lidar_scan_t& m) {
  ++n_.lidar_received;
  auto img = bridge::fromLcm(m);
  if (!img) return;
  sensors::RangeImage r = std::move(*img.value);
  r.sensor_pose_world = Eigen::Isometry3d::Identity();  // the simulator's truth: never used
  sweeps_.addScan(std::move(r));
  placePending();
}

// Sweeps are placed once a pose at or after their time has come (the localization publishes the
// pose of a sweep after the sweep), in the order they arrived (ScanPoseMatch).
void PlannerNode::placePending() {
  sweeps_.drain([this](sensors::RangeImage& img, const Eigen::Isometry3d& base) {
    Placed p;
    p.utime = img.utime;
    p.base = base;
    p.sensor = base * cfg_.base_T_lidar;
    p.image = std::move(img);
    placed(std::move(p));
  });
  n_.lidar_no_pose = static_cast<long>(sweeps_.dropped());
}

void PlannerNode::placed(Placed p) {
  ++n_.lidar_placed;
  const Eigen::Vector2d xy = p.base.translation().head<2>();
  if (last_travel_xy_) travel_since_ += (xy - *last_travel_xy_).norm();
  last_travel_xy_ = xy;
  last_placed_ = std::move(p);
  if (finished_) return;
  if (sp_scan_due_ && last_placed_->utime >= sp_event_utime_) {
    // The first sweep at the SP (the robot stands still while the terrestrial scan runs).
    sp_scan_due_ = false;
    travel_since_ = 0;
    scanStep(xy, &*last_placed_);
    return;
  }
  if (cfg_.lidar_spacing_m > 0 && travel_since_ >= cfg_.lidar_spacing_m) {
    travel_since_ = 0;
    integrate(*last_placed_);
  }
}

void PlannerNode::integrate(const Placed& p) {
  const double t0 = stopwatch_();
  const sensors::RangeImage& r = p.image;
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(r.range_m.size() / static_cast<std::size_t>(cfg_.point_stride) + 1);
  const Eigen::Matrix3f R = p.sensor.rotation().cast<float>();
  const Eigen::Vector3f t = p.sensor.translation().cast<float>();
  long k = 0;
  for (int row = 0; row < r.rows; ++row)
    for (int col = 0; col < r.cols; ++col) {
      const float d = r.range_m[static_cast<std::size_t>(row) * r.cols + col];
      if (!(d > 0)) continue;
      if (k++ % cfg_.point_stride) continue;
      pts.push_back(R * (r.direction(row, col) * d) + t);
    }
  core_.onLidarScan(p.sensor, pts);
  ++n_.lidar_integrated;
  n_.integrate_s += stopwatch_() - t0;
  if (cfg_.state_every_sweeps > 0 && ++sweeps_since_state_ >= cfg_.state_every_sweeps) writeState();
}

Eigen::Vector2d PlannerNode::robotXy() const {
  return !latest_ ? core_.position() : Eigen::Vector2d(latest_->second.translation().head<2>());
}

// ---- The mission ----

double PlannerNode::timed(const std::function<Action()>& f, Action& out) {
  const double t0 = stopwatch_();
  out = f();
  const double dt = stopwatch_() - t0;
  decisions_.push_back(dt);
  for (const auto& note : out.notes) ess::log::info(bus_.process(), ": ", note);
  return dt;
}

void PlannerNode::scanEvent(std::int64_t utime, const std::string& cause) {
  if (finished_ || scan_leg_ == leg_) return;  // one scan per SP: repeats (MISSION_STATE at 1 Hz, retries) are the same
  scan_leg_ = leg_;
  ++n_.scan_events;
  reply_acted_ = true;
  sp_event_utime_ = utime;
  sp_cause_ = cause;
  if (last_placed_ && last_placed_->utime >= utime) {
    scanStep(last_placed_->base.translation().head<2>(), &*last_placed_);
    return;
  }
  sp_scan_due_ = true;  // the next placed sweep is the SP's
}

// A terrestrial scan is under way where the robot stands: the core is brought to its ScanHere,
// the sweep at the SP integrated, the scan marked done and the next SP chosen (Sec. 3.4: while
// the terrestrial scan runs).
void PlannerNode::scanStep(const Eigen::Vector2d& xy, const Placed* sp_scan) {
  std::string note;
  Action a;
  switch (await_) {
    case Await::Sp: {
      const double off = (target_.xy - xy).norm();
      if (off > cfg_.sp_tolerance_m) note = "scanned " + metres(off) + " from the SP (" + sp_cause_ + ")";
      core_.onGoalReached(xy);
      timed([&] { return core_.next(); }, a);
      break;
    }
    case Await::Nothing: {
      const double dt = timed([&] { return core_.next(); }, a);
      sp_decision_s_ = dt;
      if (a.kind == Kind::GoTo && (a.xy - xy).norm() <= cfg_.sp_tolerance_m) {
        // The scan the controller makes at the start is the first SP's (the PK's first SP is the start).
        sp_decision_s_ = dt;
        core_.onGoalReached(xy);
        timed([&] { return core_.next(); }, a);
      } else if (a.kind != Kind::ScanHere) {
        // A scan the core did not ask for: its sweep goes into the dynamic model; the action stands.
        if (sp_scan) integrate(*sp_scan);
        PlannerSp row;
        row.index = static_cast<int>(sps_.size()) + 1;
        row.phase = "extra";
        row.xy = xy;
        row.path_m = core_.pathLength();
        row.status = "scanned";
        row.reason = "a scan the planner did not ask for (" + sp_cause_ + ")";
        sps_.push_back(row);
        take(a, dt);
        save();
        return;
      }
      break;
    }
    case Await::Scan: a = target_; break;
    case Await::Return:
    case Await::FinalReturn:
      if (sp_scan) integrate(*sp_scan);  // no SP of the core's: nothing to decide
      return;
  }
  if (a.kind != Kind::ScanHere) {
    ess::log::error(bus_.process(), ": the mission core answered ", mission::toString(a.kind), " instead of a scan; going on with it");
    take(a, 0);
    return;
  }
  await_ = Await::Scan;
  if (sp_scan) {
    integrate(*sp_scan);
    ++n_.lidar_at_sps;
  } else {
    ess::log::warn(bus_.process(), ": no LiDAR sweep at the SP (", xy.x(), ", ", xy.y(), ")");
  }
  core_.onTerrestrialScanDone();
  await_ = Await::Nothing;
  const mission::ScanPosition& s = core_.scans().back();
  PlannerSp row;
  row.index = static_cast<int>(sps_.size()) + 1;
  row.phase = mission::toString(s.phase);
  row.xy = s.xy;
  row.gain = s.gain;
  row.path_m = s.path_m;
  row.decision_s = sp_decision_s_;
  row.status = "scanned";
  row.reason = note;
  sps_.push_back(row);
  ess::log::info(bus_.process(), ": scan ", s.index, " (", row.phase, ") at (", s.xy.x(), ", ", s.xy.y(), "), path ", s.path_m, " m",
                 note.empty() ? "" : "; " + note);
  decide("while the terrestrial scan runs");
  save();
}

void PlannerNode::decide(const std::string& why) {
  Action a;
  const double dt = timed([&] { return core_.next(); }, a);
  take(a, dt);
  if (a.kind == Kind::GoTo)
    ess::log::info(bus_.process(), ": next SP (", a.xy.x(), ", ", a.xy.y(), "), ", mission::toString(a.phase), ", gain ", a.gain,
                   ", decided in ", dt, " s ", why, ": ", a.reason);
  else
    ess::log::info(bus_.process(), ": ", mission::toString(a.kind), " (", a.reason, "), decided in ", dt, " s ", why);
}

// The core's action as the reply the next request gets.
void PlannerNode::take(const Action& a, double dt) {
  target_ = a;
  Reply m;
  m.version = m.kVersion;
  m.x_m = m.y_m = m.gain = 0;
  switch (a.kind) {
    case Kind::GoTo:
    case Kind::ScanHere:  // (the first request, no scan at the start yet: scan where it stands)
      await_ = a.kind == Kind::GoTo ? Await::Sp : Await::Scan;
      sp_decision_s_ = dt;
      m.status = Reply::GO;
      m.x_m = a.xy.x();
      m.y_m = a.xy.y();
      m.gain = static_cast<double>(a.gain);
      m.reason = a.reason;
      break;
    case Kind::ReturnToStart:
      // Back to the start, the experiment ends (the controller's END OF EXPERIMENT).
      await_ = core_.phase() == mission::MissionPhase::FinalReturn ? Await::FinalReturn : Await::Return;
      m.status = Reply::DONE;
      m.reason = core_.stopReason().empty() ? a.reason : core_.stopReason();
      break;
    case Kind::Done:
      await_ = Await::Nothing;
      m.status = Reply::DONE;
      m.reason = core_.stopReason().empty() ? a.reason : core_.stopReason();
      break;
  }
  ready_ = m;
}

void PlannerNode::skip(const std::string& reason, const Eigen::Vector2d& xy) {
  core_.onGoalFailed(reason, xy);
  await_ = Await::Nothing;
  PlannerSp row;
  row.index = static_cast<int>(sps_.size()) + 1;
  row.phase = mission::toString(target_.phase);
  row.xy = target_.xy;
  row.gain = target_.gain;
  row.path_m = core_.pathLength();
  row.decision_s = sp_decision_s_;
  row.status = "skipped";
  row.reason = reason;
  sps_.push_back(row);
  ess::log::warn(bus_.process(), ": SP (", target_.xy.x(), ", ", target_.xy.y(), ") skipped: ", reason);
}

void PlannerNode::onMissionState(const ess_msgs::mission_state_t& m) {
  last_cause_ = m.cause;
  if (last_reply_ && last_reply_->status == Reply::GO && m.has_target && std::abs(m.target_x_m - last_reply_->x_m) < 1e-6 &&
      std::abs(m.target_y_m - last_reply_->y_m) < 1e-6)
    reply_acted_ = true;
  if (m.state == MS::SCANNING && (last_state_ != MS::SCANNING || m.sps_done != last_sps_done_)) scanEvent(m.utime, m.cause);
  if (m.state == MS::END_OF_EXPERIMENT) {
    eoe_seen_ = true;
    reply_acted_ = true;
    if (eoe_cause_.empty()) eoe_cause_ = m.cause;
  }
  if (m.state == MS::IDLE && eoe_seen_ && !finished_) finish(m.cause);
  last_state_ = m.state;
  last_sps_done_ = m.sps_done;
}

void PlannerNode::onRequest(const ess_msgs::next_sp_request_t& r) {
  ++n_.requests;
  if (last_reply_ && r.request_id == last_reply_->request_id) return reply(r, true);
  if (last_reply_ && !reply_acted_) return reply(r, true);  // sent again under a new id: the reply was lost
  const bool was_ready = ready_.has_value();
  const std::string& lr = r.last_result;
  const Eigen::Vector2d at(r.x_m, r.y_m);
  if (finished_) {
    Reply m;
    m.version = m.kVersion;
    m.status = Reply::DONE;
    m.x_m = m.y_m = m.gain = 0;
    m.reason = "the mission is over: " + stop_reason_;
    ready_ = m;
  } else if (lr == "scanned" || startsWith(lr, "scan failed")) {
    if (sp_scan_due_ || scan_leg_ != leg_) {
      // The scan's state never came (or its sweep did not): the step now, with what there is.
      if (scan_leg_ != leg_) ++n_.scan_events;
      scan_leg_ = leg_;
      sp_scan_due_ = false;
      scanStep(robotXy(), last_placed_ ? &*last_placed_ : nullptr);
    }
    if (startsWith(lr, "scan failed"))
      for (auto it = sps_.rbegin(); it != sps_.rend(); ++it)
        if (it->status == "scanned") {
          it->status = "skipped";
          it->reason = lr;
          break;
        }
  } else if (await_ == Await::Sp) {
    // Unreachable, refused, aborted: the SP is skipped with the reason (Sec. 5.3.1), another chosen.
    skip(lr, at);
    decide("after a failed goal");
  }
  if (!ready_) decide("on request");
  if (was_ready) ++n_.precomputed;
  reply(r, false);
}

// A new reply is on disk before it is sent: a planner killed after sending it resumes knowing it.
void PlannerNode::reply(const ess_msgs::next_sp_request_t& r, bool repeat) {
  Reply m = repeat ? *last_reply_ : *ready_;
  m.request_id = r.request_id;
  m.utime = r.utime;
  ++n_.replies;
  replies_.push_back(m);
  last_reply_ = m;
  if (repeat) {
    ++n_.repeated;
  } else {
    ready_.reset();
    reply_acted_ = false;
    ++leg_;
    if (m.status == Reply::DONE && !finished_) stop_reason_ = m.reason;
    save();
  }
  bus_.publish(msgs::kNextSpReply, m);
}

void PlannerNode::finish(const std::string& cause) {
  if (sp_scan_due_) {
    sp_scan_due_ = false;
    scanStep(robotXy(), last_placed_ ? &*last_placed_ : nullptr);
  }
  const bool delivered = last_reply_ && !ready_;
  switch (await_) {
    case Await::Return:
    case Await::FinalReturn: core_.onGoalReached(robotXy()); break;  // back at the start
    case Await::Sp:
      if (delivered) skip("the controller ended the experiment: " + eoe_cause_, robotXy());
      break;
    default: break;
  }
  if (stop_reason_.empty()) stop_reason_ = !core_.stopReason().empty() ? core_.stopReason() : "the controller ended the experiment: " + eoe_cause_;
  finished_ = true;
  ess::log::info(bus_.process(), ": the experiment ended (", cause, "): ", core_.scans().size(), " scans, ", core_.skipped().size(),
                 " SPs skipped, path ", core_.pathLength(), " m; ", stop_reason_);
  save();
}

// ---- Outputs ----

void PlannerNode::save() const {
  if (run_dir_.empty()) return;
  writeState();
  try {
    writeOutputs();
  } catch (const std::exception& e) {
    ess::log::error(bus_.process(), ": the outputs were not written: ", e.what());
  }
}

// ---- The state file ----
//
// planner.state: a header line "ess-planner-state 1 PARENT LAUNCH" (LAUNCH "-" without an id),
// then the node's fields, the core's saveState() (its own checksum), and FNV-1a 64 of all before.

namespace {
constexpr const char* kStateHeader = "ess-planner-state 1";

void putReply(ByteWriter& o, const std::optional<Reply>& r) {
  o.pod<std::uint8_t>(r.has_value());
  if (!r) return;
  std::string b(static_cast<std::size_t>(r->getEncodedSize()), '\0');
  r->encode(b.data(), 0, static_cast<int>(b.size()));
  o.str(b);
}

std::optional<Reply> getReply(ByteReader& in, const char* what) {
  if (!in.pod<std::uint8_t>(what)) return std::nullopt;
  const std::string b = in.str(what);
  Reply m;
  if (m.decode(b.data(), 0, static_cast<int>(b.size())) < 0) in.fail(std::string("a bad reply in ") + what);
  return m;
}
}  // namespace

std::string PlannerNode::stateBytes() const {
  const std::string launch = launchId();
  ByteWriter o;
  o.raw(std::string(kStateHeader) + " " + std::to_string(::getppid()) + " " + (launch.empty() ? "-" : launch) + "\n");
  o.count(sps_.size());
  for (const auto& s : sps_) {
    o.pod<std::int32_t>(s.index);
    o.str(s.phase);
    o.xy(s.xy);
    o.pod<std::uint64_t>(s.gain);
    o.pod(s.path_m);
    o.pod(s.decision_s);
    o.str(s.status);
    o.str(s.reason);
  }
  o.pod<std::int32_t>(static_cast<std::int32_t>(await_));
  o.pod<std::int32_t>(static_cast<std::int32_t>(target_.kind));
  o.xy(target_.xy);
  o.pod(target_.yaw_rad);
  o.pod<std::int32_t>(static_cast<std::int32_t>(target_.phase));
  o.pod<std::uint64_t>(target_.gain);
  o.str(target_.reason);
  o.pod(sp_decision_s_);
  putReply(o, ready_);
  putReply(o, last_reply_);
  o.pod<std::uint8_t>(reply_acted_);
  o.pod<std::int32_t>(leg_);
  o.pod<std::int32_t>(scan_leg_);
  o.pod<std::uint8_t>(sp_scan_due_);
  o.pod(sp_event_utime_);
  o.str(sp_cause_);
  o.str(last_cause_);
  o.pod(last_state_);
  o.pod<std::int32_t>(last_sps_done_);
  o.pod<std::uint8_t>(eoe_seen_);
  o.pod<std::uint8_t>(finished_);
  o.str(eoe_cause_);
  o.str(stop_reason_);
  o.count(decisions_.size());
  for (double d : decisions_) o.pod(d);
  o.pod(n_);
  o.count(trail_.size());
  for (const auto& v : trail_) o.xy(v);
  o.pod(travel_since_);
  o.pod<std::uint8_t>(last_travel_xy_.has_value());
  o.xy(last_travel_xy_.value_or(Eigen::Vector2d::Zero()));
  o.str(core_.saveState());
  o.pod(fnv1a64(o.bytes().data(), o.bytes().size()));
  return o.take();
}

bool PlannerNode::writeState() const {
  sweeps_since_state_ = 0;
  if (run_dir_.empty()) return false;
  try {
    io::writeFileAtomic(run_dir_ + "/planner.state", stateBytes());
    return true;
  } catch (const std::exception& e) {
    ess::log::error(bus_.process(), ": the state file was not written: ", e.what());
    return false;
  }
}

void PlannerNode::restore(const std::string& bytes) {
  const auto nl = bytes.find('\n');
  std::istringstream h(bytes.substr(0, nl == std::string::npos ? 0 : nl));
  std::string a, b, launch;
  long parent = 0;
  if (!(h >> a >> b >> parent >> launch) || a + " " + b != kStateHeader) throw std::invalid_argument("not an ess-planner state file");
  if (!sameLaunch(launch == "-" ? "" : launch, parent)) throw std::invalid_argument("written under another launch (another run)");
  if (bytes.size() < nl + 9) throw std::invalid_argument("cut short");
  std::uint64_t sum;
  std::memcpy(&sum, &bytes[bytes.size() - 8], 8);
  if (sum != fnv1a64(bytes.data(), bytes.size() - 8)) throw std::invalid_argument("bad checksum (damaged or cut short)");
  const std::string body = bytes.substr(0, bytes.size() - 8);
  ByteReader in(body, "planner state", nl + 1);
  std::vector<PlannerSp> sps(in.count(60, "SPs"));
  for (auto& s : sps) {
    s.index = in.pod<std::int32_t>("SPs");
    s.phase = in.str("SPs");
    s.xy = in.xy("SPs");
    s.gain = in.pod<std::uint64_t>("SPs");
    s.path_m = in.pod<double>("SPs");
    s.decision_s = in.pod<double>("SPs");
    s.status = in.str("SPs");
    s.reason = in.str("SPs");
  }
  const auto await = in.pod<std::int32_t>("the SP under way");
  if (await < 0 || await > static_cast<std::int32_t>(Await::Scan)) in.fail("bad awaited answer");
  Action target;
  const auto kind = in.pod<std::int32_t>("the SP under way");
  if (kind < 0 || kind > static_cast<std::int32_t>(Kind::Done)) in.fail("bad action kind");
  target.kind = static_cast<Kind>(kind);
  target.xy = in.xy("the SP under way");
  target.yaw_rad = in.pod<double>("the SP under way");
  const auto phase = in.pod<std::int32_t>("the SP under way");
  if (phase < 0 || phase > static_cast<std::int32_t>(mission::SpPhase::Revisit)) in.fail("bad SP phase");
  target.phase = static_cast<mission::SpPhase>(phase);
  target.gain = in.pod<std::uint64_t>("the SP under way");
  target.reason = in.str("the SP under way");
  const double sp_decision_s = in.pod<double>("the SP under way");
  auto ready = getReply(in, "the ready reply");
  auto last_reply = getReply(in, "the last reply");
  const bool reply_acted = in.pod<std::uint8_t>("the protocol") != 0;
  const int leg = in.pod<std::int32_t>("the protocol"), scan_leg = in.pod<std::int32_t>("the protocol");
  const bool sp_scan_due = in.pod<std::uint8_t>("the protocol") != 0;
  const auto sp_event_utime = in.pod<std::int64_t>("the protocol");
  std::string sp_cause = in.str("the protocol"), last_cause = in.str("the protocol");
  const auto last_state = in.pod<std::int8_t>("the protocol");
  const int last_sps_done = in.pod<std::int32_t>("the protocol");
  const bool eoe_seen = in.pod<std::uint8_t>("the end") != 0, finished = in.pod<std::uint8_t>("the end") != 0;
  std::string eoe_cause = in.str("the end"), stop_reason = in.str("the end");
  std::vector<double> decisions(in.count(8, "decision times"));
  for (auto& d : decisions) d = in.pod<double>("decision times");
  const auto counters = in.pod<PlannerCounters>("counters");
  std::vector<Eigen::Vector2d> trail(in.count(16, "the trail"));
  for (auto& v : trail) v = in.xy("the trail");
  const double travel_since = in.pod<double>("the trail");
  const bool has_travel = in.pod<std::uint8_t>("the trail") != 0;
  const Eigen::Vector2d travel_xy = in.xy("the trail");
  const std::string core = in.str("the mission");
  if (in.left() != 0) in.fail(std::to_string(in.left()) + " bytes too many");
  core_.restoreState(core);  // throws before anything of the node changed
  sps_ = std::move(sps);
  await_ = static_cast<Await>(await);
  target_ = std::move(target);
  sp_decision_s_ = sp_decision_s;
  ready_ = std::move(ready);
  last_reply_ = std::move(last_reply);
  reply_acted_ = reply_acted;
  leg_ = leg;
  scan_leg_ = scan_leg;
  sp_scan_due_ = sp_scan_due;
  sp_event_utime_ = sp_event_utime;
  sp_cause_ = std::move(sp_cause);
  last_cause_ = std::move(last_cause);
  last_state_ = last_state;
  last_sps_done_ = last_sps_done;
  eoe_seen_ = eoe_seen;
  finished_ = finished;
  eoe_cause_ = std::move(eoe_cause);
  stop_reason_ = std::move(stop_reason);
  decisions_ = std::move(decisions);
  n_ = counters;
  trail_ = std::move(trail);
  travel_since_ = travel_since;
  if (has_travel) last_travel_xy_ = travel_xy;
  if (last_reply_) replies_.push_back(*last_reply_);
}

void PlannerNode::writeOutputs() const {
  if (run_dir_.empty()) return;
  std::vector<io::SpsRow> rows;
  for (const auto& s : sps_) {
    io::SpsRow r;
    r.index = s.index;
    r.phase = s.phase;
    r.xy = s.xy;
    r.path_m = s.path_m;
    r.gain = s.gain;
    r.decision_s = s.decision_s;
    r.status = s.status;
    r.reason = s.reason;
    rows.push_back(r);
  }
  io::writeSpsCsv(run_dir_ + "/sps.csv", rows);

  Json j;
  j["format"] = "ess-planner 1";
  j["finished"] = finished_;
  j["stop_reason"] = stop_reason_;
  j["scans"] = core_.scans().size();
  j["skipped"] = core_.skipped().size();
  j["path_m"] = core_.pathLength();
  j["pk_sps"] = core_.pkPlan().size();
  Json skipped = Json::array();
  for (const auto& s : sps_)
    if (s.status == "skipped") skipped.push_back({{"index", s.index}, {"phase", s.phase}, {"x_m", s.xy.x()}, {"y_m", s.xy.y()}, {"reason", s.reason}});
  j["skipped_sps"] = skipped;
  if (ready_ && ready_->status == Reply::GO && finished_)
    j["next_sp_not_flown"] = {{"x_m", ready_->x_m}, {"y_m", ready_->y_m}, {"gain", ready_->gain}};
  const double sum = std::accumulate(decisions_.begin(), decisions_.end(), 0.0);
  j["decision_s"] = {{"count", decisions_.size()},
                     {"mean", decisions_.empty() ? 0.0 : sum / static_cast<double>(decisions_.size())},
                     {"max", decisions_.empty() ? 0.0 : *std::max_element(decisions_.begin(), decisions_.end())},
                     {"total", sum}};
  j["lidar"] = {{"received", n_.lidar_received}, {"placed", n_.lidar_placed}, {"integrated", n_.lidar_integrated},
                {"at_sps", n_.lidar_at_sps}, {"no_pose", n_.lidar_no_pose}, {"integrate_s", n_.integrate_s},
                {"integrate_ms_mean", n_.lidar_integrated ? 1e3 * n_.integrate_s / static_cast<double>(n_.lidar_integrated) : 0.0}};
  j["requests"] = {{"received", n_.requests}, {"replies", n_.replies}, {"repeated", n_.repeated}, {"precomputed", n_.precomputed}};
  j["poses"] = n_.poses;
  j["channels"] = channels();
  io::writeFileAtomic(run_dir_ + "/planner.json", j.dump(1) + "\n");

  // The SPs over the dynamic model's projection, with the driven path.
  const auto& dyn = core_.dynamicModel();
  const world::Grid2D proj = world::projectLayers(dyn.geometry(), dyn.data(), static_cast<std::uint8_t>(raycast::VoxelState::Occupied),
                                                  band_z_min_m_, band_z_max_m_);
  std::vector<Eigen::Vector2d> scanned, skip_xy;
  for (const auto& s : sps_) (s.status == "scanned" ? scanned : skip_xy).push_back(s.xy);
  std::vector<Eigen::Vector2i> trail;
  for (const auto& p : trail_)
    trail.emplace_back(static_cast<int>(std::floor((p.x() - proj.origin.x()) / proj.resolution)),
                       static_cast<int>(std::floor((p.y() - proj.origin.y()) / proj.resolution)));
  char title[256];
  std::snprintf(title, sizeof title, "ess-planner: %zu scans, %zu skipped, path %.1f m (dynamic model %.1f-%.1f m)",
                core_.scans().size(), core_.skipped().size(), core_.pathLength(), band_z_min_m_, band_z_max_m_);
  const std::string tmp = run_dir_ + "/.sps.tmp.png";
  pipeline::drawMissionPath(tmp, proj, scanned, {trail}, core_.start(), title, skip_xy);
  std::filesystem::rename(tmp, run_dir_ + "/sps.png");
}

}  // namespace ess::nodes
