#include "ess/nodes/bus.hpp"

#include "ess/msgs/channels.hpp"

#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/sim_ack_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>
#include <unistd.h>

namespace ess::nodes {
namespace {
void acknowledge(Bus& bus, const ess_msgs::sim_clock_t& m) {
  ess_msgs::sim_ack_t a;
  a.version = a.kVersion;
  a.utime = m.utime;
  a.tick = m.tick;
  a.process = bus.process();
  bus.publish(msgs::kSimAck, a);
}
}  // namespace

void Burst::hit(const std::string& who, const std::string& what) {
  ++total_;
  if (burst_++ == 0) ess::log::warn(who, ": ", what);
}

void Burst::end(const std::string& who, const std::string& kind) {
  if (burst_ > 1) ess::log::info(who, ": ", burst_, " ", kind, " in a row, ended");
  burst_ = 0;
}

Heartbeat::Heartbeat(Bus& bus, std::string name, double period_s)
    : bus_(bus), name_(std::move(name)), period_us_(static_cast<std::int64_t>(period_s * 1e6)) {}

void Heartbeat::poll(std::int64_t sim_utime, const std::string& status, bool force) {
  const std::int64_t now = wallMicros();
  if (!force && now - last_us_ < period_us_) return;
  last_us_ = now;
  ess_msgs::heartbeat_t m;
  m.version = m.kVersion;
  m.utime = std::max<std::int64_t>(0, sim_utime);
  m.wall_utime = now;
  m.process = name_;
  m.pid = static_cast<std::int32_t>(::getpid());
  m.seq = seq_++;
  m.health = m.OK;
  m.status = status;
  bus_.publish(msgs::kHeartbeat, m);
}

SimTime::SimTime(Bus& bus, TickFn on_tick) : bus_(bus), on_tick_(std::move(on_tick)) {
  bus_.subscribe<ess_msgs::sim_clock_t>(msgs::kSimClock, [this](const ess_msgs::sim_clock_t& m) { onClock(m); });
}

std::int64_t SimTime::maxJumpUs() const { return kMaxJumpSteps * std::max<std::int64_t>(step_us_, 1000); }

void SimTime::onClock(const ess_msgs::sim_clock_t& m) {
  if (!started_) return follow(m, m.step_us);
  const std::int64_t dt = m.utime - now_us_;
  if (dt > 0 && dt <= maxJumpUs()) {
    candidate_.reset();
    ignored_.end(bus_.process(), "ignored SIM_CLOCK ticks");
    return follow(m, dt);
  }
  if (candidate_ && m.tick > candidate_->tick && m.utime > candidate_->utime && m.utime - candidate_->utime <= maxJumpUs())
    candidate_ = Candidate{m.utime, m.tick, candidate_->count + 1};
  else
    candidate_ = Candidate{m.utime, m.tick, 1};
  if (candidate_->count >= kConfirmTicks) {
    ess::log::warn(bus_.process(), ": the simulation clock restarted at ", m.utime, " us (", kConfirmTicks,
                   " ticks agree): following it");
    candidate_.reset();
    ignored_.end(bus_.process(), "ignored SIM_CLOCK ticks");
    started_ = false;
    return follow(m, m.step_us);
  }
  ignored_.hit(bus_.process(), ess::log::cat("SIM_CLOCK tick ", m.tick, " at ", m.utime, " us ",
                                             dt > 0 ? "jumps ahead" : (dt < 0 ? "goes back" : "repeats"), " from ", now_us_,
                                             " us: ignored (a new timeline is followed after ", kConfirmTicks, " ticks agree)"));
  if (m.lockstep) acknowledge(bus_, m);
}

void SimTime::follow(const ess_msgs::sim_clock_t& m, std::int64_t step_us) {
  if (!started_) step_us_ = m.step_us;
  started_ = true;
  now_us_ = m.utime;
  ++ticks_;
  // Guarded here too, so that a failing tick is still acknowledged (lockstep goes on).
  if (!m.paused && on_tick_) bus_.guarded(msgs::kSimClock, [&] { on_tick_(m.utime, step_us); });
  if (m.lockstep) acknowledge(bus_, m);
}

void SimClockConfig::checkValid() const {
  if (!(rate >= 0) || !std::isfinite(rate)) throw std::invalid_argument("SimClockConfig: rate must be >= 0 (0: as fast as possible)");
  if (step_us <= 0 || step_us > bridge::kMaxClockStepUs)
    throw std::invalid_argument("SimClockConfig: step_us must be positive and at most " + std::to_string(bridge::kMaxClockStepUs));
  if (start_utime < 0) throw std::invalid_argument("SimClockConfig: negative start_utime");
  if (lockstep && participants.empty()) throw std::invalid_argument("SimClockConfig: lockstep needs participants");
}

SimClock::SimClock(Bus& bus, SimClockConfig cfg) : bus_(bus), cfg_(std::move(cfg)), next_us_(cfg_.start_utime) {
  cfg_.checkValid();
  bus_.subscribe<ess_msgs::sim_ack_t>(msgs::kSimAck, [this](const ess_msgs::sim_ack_t& a) {
    if (a.tick != last_tick_) return;
    if (std::find(acked_.begin(), acked_.end(), a.process) == acked_.end()) acked_.push_back(a.process);
  });
}

void SimClock::publishTick() {
  ess_msgs::sim_clock_t m;
  m.version = m.kVersion;
  m.utime = next_us_;
  m.step_us = cfg_.step_us;
  m.tick = tick_;
  m.rate = cfg_.rate;
  m.lockstep = cfg_.lockstep;
  m.paused = false;
  acked_.clear();
  last_tick_ = tick_;
  bus_.publish(msgs::kSimClock, m);
  ++tick_;
  next_us_ += cfg_.step_us;
}

bool SimClock::acked() const {
  if (!cfg_.lockstep) return true;
  for (const auto& p : cfg_.participants)
    if (std::find(acked_.begin(), acked_.end(), p) == acked_.end()) return false;
  return true;
}

void SimClock::run(const std::function<bool()>& keep_going, std::int64_t end_utime, const std::function<void()>& between) {
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  const std::int64_t sim0 = next_us_;
  while (keep_going() && (end_utime < 0 || next_us_ <= end_utime)) {
    if (cfg_.rate > 0) {
      // Tick k is due at wall0 + (sim_k - sim0) / rate.
      const auto due = wall0 + std::chrono::microseconds(static_cast<std::int64_t>(static_cast<double>(next_us_ - sim0) / cfg_.rate));
      while (keep_going()) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(due - Clock::now()).count();
        if (left <= 0) break;
        bus_.lcm().handleTimeout(static_cast<int>(std::min<long long>(left, 50)));
      }
    }
    publishTick();
    if (cfg_.lockstep) {
      const auto t0 = Clock::now();
      bool warned = false;
      while (keep_going() && !acked()) {
        bus_.lcm().handleTimeout(20);
        if (!warned && Clock::now() - t0 > std::chrono::duration<double>(cfg_.ack_timeout_s)) {
          ess::log::warn(bus_.process(), ": tick ", tick_ - 1, " not acknowledged by every participant after ",
                         cfg_.ack_timeout_s, " s; waiting");
          warned = true;
        }
      }
    } else {
      bus_.drain();
      if (cfg_.rate == 0) std::this_thread::yield();
    }
    if (between) between();
  }
}

}  // namespace ess::nodes
