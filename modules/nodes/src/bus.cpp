#include "ess/nodes/bus.hpp"

#include "ess/msgs/channels.hpp"

#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/sim_ack_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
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

std::optional<HeartbeatKey> heartbeatKeyFromEnv() {
  const char* e = std::getenv("ESS_HEARTBEAT_KEY");
  if (!e || std::strlen(e) != 32) return std::nullopt;
  HeartbeatKey k{};
  auto hex = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) ? c - '0' : std::isxdigit(static_cast<unsigned char>(c)) ? (std::tolower(c) - 'a' + 10) : -1; };
  for (std::size_t i = 0; i < 16; ++i) {
    const int hi = hex(e[2 * i]), lo = hex(e[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    k[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return k;
}

std::uint64_t sipHash24(const HeartbeatKey& key, const void* data, std::size_t n) {
  const auto* in = static_cast<const std::uint8_t*>(data);
  auto le64 = [](const std::uint8_t* p) {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  };
  auto rotl = [](std::uint64_t x, int b) { return (x << b) | (x >> (64 - b)); };
  const std::uint64_t k0 = le64(key.data()), k1 = le64(key.data() + 8);
  std::uint64_t v0 = 0x736f6d6570736575ULL ^ k0, v1 = 0x646f72616e646f6dULL ^ k1, v2 = 0x6c7967656e657261ULL ^ k0,
                v3 = 0x7465646279746573ULL ^ k1;
  auto round = [&] {
    v0 += v1; v1 = rotl(v1, 13); v1 ^= v0; v0 = rotl(v0, 32);
    v2 += v3; v3 = rotl(v3, 16); v3 ^= v2;
    v0 += v3; v3 = rotl(v3, 21); v3 ^= v0;
    v2 += v1; v1 = rotl(v1, 17); v1 ^= v2; v2 = rotl(v2, 32);
  };
  const std::size_t end = n - n % 8;
  for (std::size_t i = 0; i < end; i += 8) {
    const std::uint64_t m = le64(in + i);
    v3 ^= m;
    round();
    round();
    v0 ^= m;
  }
  std::uint64_t b = static_cast<std::uint64_t>(n) << 56;
  for (std::size_t i = 0; i < n % 8; ++i) b |= static_cast<std::uint64_t>(in[end + i]) << (8 * i);
  v3 ^= b;
  round();
  round();
  v0 ^= b;
  v2 ^= 0xff;
  for (int i = 0; i < 4; ++i) round();
  return v0 ^ v1 ^ v2 ^ v3;
}

std::int64_t heartbeatAuth(const HeartbeatKey& key, const ess_msgs::heartbeat_t& m) {
  ess_msgs::heartbeat_t c = m;
  c.auth = 0;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(c.getEncodedSize()));
  c.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return static_cast<std::int64_t>(sipHash24(key, buf.data(), buf.size()));
}

Heartbeat::Heartbeat(Bus& bus, std::string name, double period_s, double stall_s)
    : bus_(bus), name_(std::move(name)), period_us_(static_cast<std::int64_t>(period_s * 1e6)),
      stall_us_(static_cast<std::int64_t>(stall_s * 1e6)), key_(heartbeatKeyFromEnv()), seen_(bus.work()),
      progress_us_(wallMicros()) {
  std::random_device rd;
  while (token_ == 0) token_ = static_cast<std::int64_t>((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
}

void Heartbeat::poll(std::int64_t sim_utime, const std::string& status, bool force) {
  const std::int64_t now = wallMicros();
  if (!force && now - last_us_ < period_us_) return;
  last_us_ = now;
  const Bus::Work& w = bus_.work();
  if (w.handled != seen_.handled || w.offered == seen_.offered) {  // progress, or nothing to do
    seen_ = w;
    progress_us_ = now;
  }
  stalled_ = stall_us_ > 0 && now - progress_us_ > stall_us_;
  ess_msgs::heartbeat_t m;
  m.version = m.kVersion;
  m.utime = std::max<std::int64_t>(0, sim_utime);
  m.wall_utime = now;
  m.process = name_;
  m.pid = static_cast<std::int32_t>(::getpid());
  m.seq = seq_++;
  m.health = stalled_ ? m.FAILED : m.OK;
  m.status = stalled_ ? ess::log::cat("stalled: ", w.offered - seen_.offered, " clock ticks not handled for ",
                                      static_cast<double>(now - progress_us_) * 1e-6, " s; ", status)
                      : status;
  m.progress = w.handled;
  m.token = token_;
  m.auth = 0;
  if (key_) m.auth = heartbeatAuth(*key_, m);
  bus_.publish(msgs::kHeartbeat, m);
}

bool Bus::inject(const lcm::ReceiveBuffer* rb, const std::string& ch, Handler* h) {
  deliverDue();
  // Mission time: the simulation clock's when there is one, else the steady time since the bus
  // started (the field).
  if (ch == msgs::kSimClock) {
    ess_msgs::sim_clock_t m;
    if (m.decode(rb->data, 0, static_cast<int>(rb->data_size)) > 0) mission_us_ = m.utime;
  }
  const double mission_s = static_cast<double>(mission_us_ >= 0 ? mission_us_ : steadyMicros() - bus_start_us_) * 1e-6;
  switch (faults_->decide(ch, mission_s)) {
    case FaultInjector::Verdict::Deliver:
      return true;
    case FaultInjector::Verdict::Drop:
      return false;
    case FaultInjector::Verdict::Delay: {
      const auto* p = static_cast<const std::uint8_t*>(rb->data);
      held_.push_back(Held{h, ch, std::vector<std::uint8_t>(p, p + rb->data_size), rb->recv_utime, steadyMicros() + faults_->delayUs()});
      return false;
    }
  }
  return true;
}

const char* toString(ClockSource s) { return s == ClockSource::Wall ? "wall" : "sim"; }

ClockSource parseClockSource(const std::string& word) {
  if (word == "sim") return ClockSource::Sim;
  if (word == "wall") return ClockSource::Wall;
  throw std::invalid_argument("clock source '" + word + "': expected sim or wall");
}

std::int64_t steadyMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void NodeClockConfig::checkValid() const {
  if (wall_tick_us <= 0 || wall_tick_us > 1000000) throw std::invalid_argument("clock: wall_tick_us must be in (0, 1 s]");
}

WallTime::WallTime(Bus& bus, TickFn on_tick, std::int64_t tick_us, NowFn now)
    : bus_(bus), on_tick_(std::move(on_tick)), tick_us_(tick_us), now_(now ? std::move(now) : NowFn(steadyMicros)) {
  if (tick_us_ <= 0) throw std::invalid_argument("WallTime: tick_us must be > 0");
  last_us_ = now_() - tick_us_;  // the first poll ticks
}

void WallTime::poll() {
  const std::int64_t t = now_();
  if (t - last_us_ < tick_us_) return;
  const std::int64_t step = t - last_us_;
  last_us_ = t;
  ++ticks_;
  ++bus_.work().offered;
  if (!on_tick_ || bus_.guarded("wall clock", [&] { on_tick_(t, step); })) ++bus_.work().handled;
}

std::unique_ptr<NodeTime> makeNodeTime(Bus& bus, const NodeClockConfig& cfg, NodeTime::TickFn on_tick, WallTime::NowFn wall_now) {
  cfg.checkValid();
  if (cfg.source == ClockSource::Wall) return std::make_unique<WallTime>(bus, std::move(on_tick), cfg.wall_tick_us, std::move(wall_now));
  return std::make_unique<SimTime>(bus, std::move(on_tick));
}

SimTime::SimTime(Bus& bus, TickFn on_tick) : bus_(bus), on_tick_(std::move(on_tick)) {
  bus_.subscribe<ess_msgs::sim_clock_t>(msgs::kSimClock, [this](const ess_msgs::sim_clock_t& m) { onClock(m); });
}

std::int64_t SimTime::maxJumpUs() const { return kMaxJumpSteps * std::max<std::int64_t>(step_us_, 1000); }

void SimTime::onClock(const ess_msgs::sim_clock_t& m) {
  ++bus_.work().offered;
  if (!started_) return follow(m, m.step_us);
  const std::int64_t dt = m.utime - now_us_;
  if (dt == 0 && m.tick == tick_) {  // the lockstep clock sent this tick again: acknowledged, quietly
    ++bus_.work().handled;             // (nothing is left undone: the health stays OK)
    if (m.lockstep) acknowledge(bus_, m);
    return;
  }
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
  tick_ = m.tick;
  ++ticks_;
  // Guarded here too, so that a failing tick is still acknowledged (lockstep goes on).
  if (m.paused || !on_tick_ || bus_.guarded(msgs::kSimClock, [&] { on_tick_(m.utime, step_us); })) ++bus_.work().handled;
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
  last_msg_ = m;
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
      auto resent = t0;
      bool warned = false;
      while (keep_going() && !acked()) {
        bus_.lcm().handleTimeout(20);
        if (!acked() && Clock::now() - resent > std::chrono::milliseconds(kResendMs)) {
          bus_.publish(msgs::kSimClock, *last_msg_);  // late or lost: the same tick again
          resent = Clock::now();
          if (between) between();
        }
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
