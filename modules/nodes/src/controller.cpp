#include "ess/nodes/controller.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/msgs/channels.hpp"

#include <algorithm>
#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/nav_status_t.hpp>
#include <ess_msgs/next_sp_reply_t.hpp>
#include <ess_msgs/next_sp_request_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_progress_t.hpp>
#include <ess_msgs/scan_request_t.hpp>
#include <ess_msgs/teleop_t.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace ess::nodes {

using navigation::Action;
using navigation::ActionKind;
using navigation::Event;
using navigation::EventKind;
using navigation::MissionState;

void ControllerConfig::checkValid() const {
  mission.checkValid();
  pad.checkValid();
  if (!(goal_tolerance_m > 0) || !(stopped_v_mps > 0) || !(stopped_w_radps > 0) || !(state_period_s > 0) || !(retry_s > 0) ||
      !(stop_wait_s >= 0) || scan_retries < 0)
    throw std::invalid_argument("controller: goal_tolerance_m, stopped_v_mps, stopped_w_radps, state_period_s, retry_s must be > 0, stop_wait_s >= 0");
}

std::string formatJournal(const navigation::MissionSnapshot& s, std::int64_t next_id) {
  Json j;
  j["format"] = "ess-controller-journal 1";
  j["state"] = navigation::toString(s.state);
  j["before_teleop"] = navigation::toString(s.before_teleop);
  j["sps_done"] = s.sps_done;
  j["start"] = {s.start.x(), s.start.y()};
  j["target"] = {s.target.x(), s.target.y()};
  j["has_target"] = s.has_target;
  j["robot"] = {s.robot.x(), s.robot.y()};
  j["experiment_start_s"] = s.experiment_start_s;
  j["state_since_s"] = s.state_since_s;
  j["paused"] = s.paused;
  Json scans = Json::array();
  for (std::size_t k = 0; k < s.scans.size(); ++k)
    scans.push_back({{"x", s.scans[k].x()}, {"y", s.scans[k].y()}, {"note", k < s.scan_notes.size() ? s.scan_notes[k] : ""}});
  j["scans"] = scans;
  // The note of the scan under way (SCANNING: why it scans here; its position comes at its end).
  Json pending = Json::array();
  for (std::size_t k = s.scans.size(); k < s.scan_notes.size(); ++k) pending.push_back(s.scan_notes[k]);
  j["pending_notes"] = pending;
  j["next_id"] = next_id;
  return j.dump(1) + "\n";
}

navigation::MissionSnapshot parseJournal(const std::string& text, const std::string& path, std::int64_t& next_id) {
  navigation::MissionSnapshot s;
  try {
    const Json j = Json::parse(text);
    if (j.at("format") != "ess-controller-journal 1") throw std::runtime_error("not a controller journal");
    auto state = [&](const char* k) {
      const auto st = navigation::missionStateFrom(j.at(k).get<std::string>());
      if (!st) throw std::runtime_error(std::string(k) + ": unknown state");
      return *st;
    };
    auto xy = [&](const char* k) {
      const auto& a = j.at(k);
      const Eigen::Vector2d v(a.at(0).get<double>(), a.at(1).get<double>());
      if (!v.allFinite()) throw std::runtime_error(std::string(k) + " is not finite");
      return v;
    };
    s.state = state("state");
    s.before_teleop = state("before_teleop");
    s.sps_done = j.at("sps_done").get<int>();
    if (s.sps_done < 0) throw std::runtime_error("negative sps_done");
    s.start = xy("start");
    s.target = xy("target");
    s.has_target = j.at("has_target").get<bool>();
    s.robot = xy("robot");
    s.experiment_start_s = j.at("experiment_start_s").get<double>();
    s.state_since_s = j.at("state_since_s").get<double>();
    s.paused = j.at("paused").get<bool>();
    for (const auto& e : j.at("scans")) {
      s.scans.emplace_back(e.at("x").get<double>(), e.at("y").get<double>());
      s.scan_notes.push_back(e.at("note").get<std::string>());
    }
    if (j.contains("pending_notes"))  // journals before it had none
      for (const auto& n : j.at("pending_notes")) s.scan_notes.push_back(n.get<std::string>());
    next_id = j.at("next_id").get<std::int64_t>();
  } catch (const std::exception& e) {
    throw ParseError(path, 0, std::string("bad controller journal: ") + e.what());
  }
  return s;
}

namespace {
ControllerConfig checked(ControllerConfig c) {
  c.checkValid();
  return c;
}
navigation::MissionFsm makeFsm(const ControllerConfig& cfg, const Eigen::Vector2d& start, bool& resumed, std::int64_t& next_id) {
  if (!cfg.journal_path.empty() && std::filesystem::exists(cfg.journal_path)) {
    const auto snap = parseJournal(io::readFile(cfg.journal_path), cfg.journal_path, next_id);
    resumed = true;
    return navigation::MissionFsm(cfg.mission, snap);
  }
  return navigation::MissionFsm(cfg.mission, start);
}
}  // namespace

ControllerNode::ControllerNode(Bus& bus, ControllerConfig cfg, const Eigen::Vector2d& start, WallTime::NowFn wall_now)
    : bus_(bus),
      cfg_(checked(std::move(cfg))),
      time_(makeNodeTime(bus, cfg_.clock, [this](std::int64_t u, std::int64_t) { onTick(u); }, std::move(wall_now))),
      fsm_(makeFsm(cfg_, start, resumed_, next_id_)),
      pad_(cfg_.pad) {
  if (resumed_) {
    started_ = true;
    ess::log::info(bus_.process(), ": continuing from the journal ", cfg_.journal_path, " in ", navigation::toString(fsm_.state()), " after ",
                   fsm_.snapshot().sps_done, " scans");
  }
  bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [this](const ess_msgs::pose_cov_t& m) {
    const auto p = bridge::fromLcm(m);
    if (!p || !pose_order_.accept(p->utime)) return;
    fsm_.setRobot(p->pose.translation().head<2>());
    have_pose_ = true;
  });
  bus_.subscribe<ess_msgs::controller_state_t>(msgs::kBaseState, [this](const ess_msgs::controller_state_t& m) {
    if (!base_order_.accept(m.utime)) return;  // a late one would say the base moves again
    base_moving_ = std::abs(m.v_mps) > cfg_.stopped_v_mps || std::abs(m.w_radps) > cfg_.stopped_w_radps;
    if (!base_moving_ && fsm_.state() == MissionState::Stuck) handle(event(EventKind::BaseStopped, "v = " + std::to_string(m.v_mps)));
  });
  bus_.subscribe<ess_msgs::nav_status_t>(msgs::kNavStatus, [this](const ess_msgs::nav_status_t& m) {
    if (m.goal_id != goal_id_) return;
    goal_heard_s_ = nowS();
    using S = ess_msgs::nav_status_t;
    if (m.state == S::ACTIVE) return handle(event(EventKind::NavActive, ess::log::sanitize(m.message, 120)));
    if (m.state == S::REACHED) {
      goal_id_ = -1;
      return handle(event(EventKind::NavReached, ess::log::sanitize(m.message, 120)));
    }
    if (m.state == S::FAILED) {
      goal_id_ = -1;
      auto e = event(EventKind::NavFailed, ess::log::sanitize(m.message, 160));
      e.has_xy = m.has_checkpoint;
      e.xy = {m.checkpoint_x_m, m.checkpoint_y_m};
      return handle(e);
    }
  });
  bus_.subscribe<ess_msgs::scan_done_t>(msgs::kScanDone, [this](const ess_msgs::scan_done_t& m) {
    if (m.request_id != scan_id_) return;
    scan_id_ = -1;
    last_result_ = "scanned";
    handle(event(EventKind::ScanDone, "scan " + std::to_string(m.request_id)));
  });
  // A scan under way is answered: it is asked again only retry_s after it should have ended.
  bus_.subscribe<ess_msgs::scan_progress_t>(msgs::kScanProgress, [this](const ess_msgs::scan_progress_t& m) {
    if (m.request_id != scan_id_) return;
    scan_sent_s_ = std::max(scan_sent_s_, nowS() + static_cast<double>(m.remaining_us) * 1e-6);
  });
  bus_.subscribe<ess_msgs::scan_failed_t>(msgs::kScanFailed, [this](const ess_msgs::scan_failed_t& m) {
    if (m.request_id != scan_id_) return;
    const std::string why = ess::log::sanitize(m.reason, 120);
    if (scan_tries_ < cfg_.scan_retries) {
      ess::log::warn(bus_.process(), ": scan ", m.request_id, " refused (", why, "): asking again in ", cfg_.retry_s, " s");
      scan_sent_s_ = nowS();  // onTick asks again after retry_s, once the base stands still
      return;
    }
    scan_id_ = -1;
    last_result_ = "scan failed: " + why;
    handle(event(EventKind::ScanDone, "scan failed: " + why));
  });
  bus_.subscribe<ess_msgs::next_sp_reply_t>(msgs::kNextSpReply, [this](const ess_msgs::next_sp_reply_t& m) {
    if (m.request_id != sp_request_id_) return;
    sp_request_id_ = -1;
    if (m.status == ess_msgs::next_sp_reply_t::DONE) return handle(event(EventKind::PlannerDone, ess::log::sanitize(m.reason, 120)));
    auto e = event(EventKind::NextSp, "gain " + std::to_string(m.gain));
    e.xy = {m.x_m, m.y_m};
    e.has_xy = true;
    handle(e);
  });
  bus_.subscribe<ess_msgs::teleop_t>(msgs::kTeleop, [this](const ess_msgs::teleop_t& m) {
    navigation::PadIntent in;
    if (m.num_axes == 0 && m.num_buttons == 0) {
      in = pad_.lost();
      ess::log::warn(bus_.process(), ": the game pad is gone");
    } else {
      navigation::PadState pad;
      for (int k = 0; k < m.num_axes && k < navigation::xbox::kAxes; ++k) pad.axes[k] = m.axes[k];
      for (int k = 0; k < m.num_buttons && k < navigation::xbox::kButtons; ++k) pad.buttons[k] = m.buttons[k];
      in = pad_.update(pad);
    }
    if (in.teleop_in) handle(event(EventKind::TeleopIn, "LT held"));
    if (in.teleop_out) handle(event(EventKind::TeleopOut, "LT released"));
    if (in.a) handle(event(EventKind::ButtonA, "operator"));
    if (in.b) handle(event(EventKind::ButtonB, "operator"));
    if (in.x) handle(event(EventKind::ButtonX, "operator"));
    if (in.y) handle(event(EventKind::ButtonY, "operator"));
    if (in.start) {
      ess_msgs::nav_command_t c;
      c.version = c.kVersion;
      c.utime = time_->nowUs();
      c.command = c.CLEAR_MAP;
      c.goal_id = -1;
      c.requester = bus_.process();
      bus_.publish(msgs::kNavCommand, c);
      ess::log::info(bus_.process(), ": operator: Start (clear the navigation's local map)");
    }
  });
}

double ControllerNode::nowS() const { return static_cast<double>(time_->nowUs()) * 1e-6; }

Event ControllerNode::event(EventKind k, const std::string& reason) const {
  Event e;
  e.kind = k;
  e.time_s = nowS();
  e.reason = reason;
  return e;
}

void ControllerNode::start() {
  if (started_ && fsm_.state() != MissionState::Idle) return;
  started_ = true;
  handle(event(EventKind::Start, "ready"));
}

void ControllerNode::handle(const Event& e) {
  const std::size_t before = fsm_.transitions().size();
  const auto actions = fsm_.handle(e);
  const auto& tr = fsm_.transitions();
  for (; logged_ < tr.size(); ++logged_)
    ess::log::info(bus_.process(), ": ", navigation::toString(tr[logged_].from), " -> ", navigation::toString(tr[logged_].to), " (",
                   tr[logged_].cause, ") at ", tr[logged_].time_s, " s");
  apply(actions);
  if (!actions.empty() || tr.size() != before) {
    saveJournal();
    publishState();
  }
}

void ControllerNode::apply(const std::vector<Action>& actions) {
  for (const auto& a : actions) {
    switch (a.kind) {
      case ActionKind::RequestScan: {
        scan_id_ = next_id_++;
        scan_tries_ = 0;
        // A base still rolling out at the SP would be refused ("the robot is moving"): wait for it.
        scan_waiting_ = base_moving_ && cfg_.stop_wait_s > 0;
        scan_wait_since_s_ = nowS();
        if (!scan_waiting_) sendScanRequest();
        break;
      }
      case ActionKind::RequestNextSp: {
        sp_request_id_ = next_id_++;
        sp_sent_s_ = nowS();
        ess_msgs::next_sp_request_t r;
        r.version = r.kVersion;
        r.utime = time_->nowUs();
        r.request_id = sp_request_id_;
        r.x_m = fsm_.snapshot().robot.x();
        r.y_m = fsm_.snapshot().robot.y();
        r.sps_done = fsm_.snapshot().sps_done;
        r.last_result = a.why.rfind("the goal was refused", 0) == 0 ? a.why : last_result_;
        bus_.publish(msgs::kNextSpRequest, r);
        break;
      }
      case ActionKind::SendGoal: {
        goal_id_ = next_id_++;
        ess_msgs::nav_goal_t g;
        g.version = g.kVersion;
        g.utime = time_->nowUs();
        g.goal_id = goal_id_;
        g.x_m = a.xy.x();
        g.y_m = a.xy.y();
        g.yaw_rad = 0;
        g.use_yaw = false;
        g.tolerance_m = cfg_.goal_tolerance_m;
        bus_.publish(msgs::kNavGoal, g);
        goal_ = g;
        goal_heard_s_ = nowS();
        break;
      }
      case ActionKind::CancelGoal:
      case ActionKind::StopBase: {
        if (goal_id_ < 0 && a.kind == ActionKind::CancelGoal) break;
        ess_msgs::nav_command_t c;
        c.version = c.kVersion;
        c.utime = time_->nowUs();
        c.command = c.CANCEL;
        c.goal_id = -1;
        c.requester = bus_.process();
        bus_.publish(msgs::kNavCommand, c);
        goal_id_ = -1;
        break;
      }
    }
  }
}

void ControllerNode::sendScanRequest() {
  scan_waiting_ = false;
  scan_sent_s_ = nowS();
  char name[32];
  std::snprintf(name, sizeof name, "sp%02d", fsm_.snapshot().sps_done + 1);
  ess_msgs::scan_request_t r;
  r.version = r.kVersion;
  r.utime = time_->nowUs();
  r.request_id = scan_id_;
  r.requester = bus_.process();
  r.name = name;
  bus_.publish(msgs::kScanRequest, r);
}

void ControllerNode::onTick(std::int64_t utime) {
  bus_.work().handled++;
  const double t = nowS();
  if (!started_ && cfg_.autostart && have_pose_) start();
  if (resumed_ && !resume_done_ && have_pose_) {
    // The first tick after a restart with a pose of the robot (the navigation refuses a goal
    // before it has one: a resumed launch starts every process at once): continue what the
    // journal says was under way.
    resume_done_ = true;
    const auto actions = fsm_.resumeActions();
    // The navigation may still drive the goal of the controller before the restart, under an id
    // this one no longer knows, and would refuse the new one as busy: cancel it first.
    if (std::any_of(actions.begin(), actions.end(), [](const auto& a) { return a.kind == ActionKind::SendGoal; })) {
      ess_msgs::nav_command_t c;
      c.version = c.kVersion;
      c.utime = time_->nowUs();
      c.command = c.CANCEL;
      c.goal_id = -1;
      c.requester = bus_.process() + " (restarted)";
      bus_.publish(msgs::kNavCommand, c);
    }
    apply(actions);
    publishState();
  }
  // Requests without an answer are sent again (a lost message, a process that restarted).
  if (sp_request_id_ >= 0 && t - sp_sent_s_ > cfg_.retry_s && fsm_.state() == MissionState::ReadyToMove)
    apply({{ActionKind::RequestNextSp, {}, "again (no reply)"}});
  if (scan_waiting_ && scan_id_ >= 0 && fsm_.state() == MissionState::Scanning && (!base_moving_ || t - scan_wait_since_s_ > cfg_.stop_wait_s))
    sendScanRequest();
  if (scan_id_ >= 0 && !scan_waiting_ && t - scan_sent_s_ > cfg_.retry_s && fsm_.state() == MissionState::Scanning && !base_moving_) {
    const int tries = scan_tries_ + 1;
    apply({{ActionKind::RequestScan, {}, "again"}});
    scan_tries_ = tries;
  }
  if (goal_id_ >= 0 && goal_.goal_id == goal_id_ && t - goal_heard_s_ > cfg_.retry_s) {
    ess::log::warn(bus_.process(), ": no NAV_STATUS of goal ", goal_id_, " for ", t - goal_heard_s_,
                   " s (did the navigation restart?): sending it again");
    goal_.utime = time_->nowUs();
    bus_.publish(msgs::kNavGoal, goal_);
    goal_heard_s_ = t;
    ++goal_resends_;
  }
  handle(event(EventKind::Tick));
  if (t - last_state_pub_s_ >= cfg_.state_period_s) publishState();
}

void ControllerNode::publishState() {
  last_state_pub_s_ = nowS();
  const auto& s = fsm_.snapshot();
  ess_msgs::mission_state_t m;
  m.version = m.kVersion;
  m.utime = time_->nowUs();
  m.state = static_cast<std::int8_t>(s.state);
  const auto& tr = fsm_.transitions();
  m.previous = static_cast<std::int8_t>(tr.empty() ? s.state : tr.back().from);
  m.cause = tr.empty() ? (resumed_ ? "continued from the journal" : "") : tr.back().cause;
  m.sps_done = s.sps_done;
  m.has_target = s.has_target;
  m.target_x_m = s.target.x();
  m.target_y_m = s.target.y();
  m.paused = s.paused;
  bus_.publish(msgs::kMissionState, m);
}

void ControllerNode::saveJournal() {
  if (cfg_.journal_path.empty()) return;
  try {
    io::writeFileAtomic(cfg_.journal_path, formatJournal(fsm_.snapshot(), next_id_));
  } catch (const std::exception& e) {
    ess::log::error(bus_.process(), ": the journal was not written: ", e.what());
  }
}

void ControllerNode::writeTimeline(const std::string& path) const {
  drawMissionTimeline(fsm_.transitions(), nowS(), path, time_->source() == ClockSource::Wall ? "wall-clock" : "simulated");
}

void drawMissionTimeline(const std::vector<navigation::Transition>& tr, double end_s, const std::string& path, const std::string& time_kind) {
  const int W = 1200, row = 34, left = 190, top = 50, n = navigation::kMissionStates, H = top + n * row + 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double t0 = tr.empty() ? 0.0 : tr.front().time_s, t1 = std::max(end_s, t0 + 1e-3);
  auto X = [&](double t) { return left + static_cast<int>((t - t0) / (t1 - t0) * (W - left - 30)); };
  const cv::Scalar colours[] = {{160, 160, 160}, {200, 120, 40}, {60, 180, 220}, {60, 170, 60}, {40, 40, 220},
                                {30, 110, 230}, {160, 60, 160}, {200, 60, 200}, {40, 40, 40}};
  cv::putText(img, "mission state over " + time_kind + " time (s)", {left, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 0}, 2);
  for (int s = 0; s < n; ++s) {
    const int y = top + s * row;
    cv::putText(img, navigation::toString(static_cast<MissionState>(s)), {10, y + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1);
    cv::line(img, {left, y + row - 1}, {W - 30, y + row - 1}, {230, 230, 230}, 1);
  }
  for (std::size_t k = 0; k < tr.size(); ++k) {
    const double a = tr[k].time_s, b = k + 1 < tr.size() ? tr[k + 1].time_s : t1;
    const int s = static_cast<int>(tr[k].to), y = top + s * row;
    cv::rectangle(img, {X(a), y + 5}, {std::max(X(a) + 2, X(b)), y + row - 6}, colours[s], cv::FILLED);
    if (k > 0) {
      const int yf = top + static_cast<int>(tr[k].from) * row + row / 2;
      cv::line(img, {X(a), yf}, {X(a), y + row / 2}, {120, 120, 120}, 1);
    }
  }
  for (int k = 0; k <= 10; ++k) {
    const double t = t0 + (t1 - t0) * k / 10.0;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0f", t);
    cv::putText(img, buf, {X(t) - 10, top + n * row + 25}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1);
  }
  std::vector<uchar> png;
  cv::imencode(".png", img, png);
  io::writeFileAtomic(path, std::string(png.begin(), png.end()));
}

}  // namespace ess::nodes
