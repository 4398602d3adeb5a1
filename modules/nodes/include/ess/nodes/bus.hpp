#pragma once
// A process's view of LCM: typed subscriptions that decode safely (a malformed message is logged
// and counted, never a crash), validated publishing, the heartbeat, and the simulation clock as
// followed by a participant.

#include "ess/bridge/codec.hpp"
#include "ess/common/log.hpp"
#include "ess/nodes/faults.hpp"

#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ess::nodes {

/// Counts events of one kind (rejected clock ticks, failing handlers, forged poses) and logs the
/// first of each burst only: a flood costs one log line, and the burst's end says how long it was.
class Burst {
 public:
  /// Counts one; logs "who: what" (a warning) when it starts a burst.
  void hit(const std::string& who, const std::string& what);
  /// A normal event again: ends the burst, logging its length when it had more than one.
  void end(const std::string& who, const std::string& kind);
  std::size_t total() const { return total_; }

 private:
  std::size_t total_ = 0, burst_ = 0;
};

/// The steady clock in microseconds (std::chrono::steady_clock: never jumps, not the epoch).
std::int64_t steadyMicros();

/// The newest-wins rule of a state stream (poses, base states, velocity commands): a message
/// older than the newest one accepted is stale (a late or reordered delivery: UDP, or [faults]
/// delay) and is ignored, counted; one of the same time (a repeat) is harmless and accepted. One
/// far older (by more than `reset_us`) is a stream that started again (a respawned process, a new
/// timeline): accepted.
class NewestOnly {
 public:
  explicit NewestOnly(std::int64_t reset_us = 5'000'000) : reset_us_(reset_us) {}
  bool accept(std::int64_t utime) {
    if (have_ && utime < last_ && last_ - utime < reset_us_) {
      ++stale_;
      return false;
    }
    have_ = true;
    last_ = utime;
    return true;
  }
  std::size_t stale() const { return stale_; }

 private:
  std::int64_t reset_us_, last_ = 0;
  bool have_ = false;
  std::size_t stale_ = 0;
};

class Bus {
 public:
  /// With ESS_FAULTS in the environment (ess-launch's [faults]), the bus injects its faults into
  /// every message it receives (a malformed ESS_FAULTS throws ParseError).
  Bus(lcm::LCM& lcm, std::string process) : lcm_(lcm), process_(std::move(process)) { setFaults(faultsFromEnv()); }
  ~Bus() {
    for (auto* s : subs_) lcm_.unsubscribe(s);
  }
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  lcm::LCM& lcm() { return lcm_; }
  const std::string& process() const { return process_; }

  /// Calls `f` with every well-formed T arriving on `channel`; logs and counts the others. A
  /// message that decodes but fails validation (e.g. a request with an unsafe name) also goes to
  /// `invalid` with the reason, when given, so that it can be answered.
  template <typename T>
  void subscribe(const std::string& channel, std::function<void(const T&)> f,
                 std::function<void(const T&, const std::string& why)> invalid = {}) {
    auto h = std::make_unique<Handler>();
    h->bus = this;
    h->fn = [f = std::move(f), invalid = std::move(invalid), this](const lcm::ReceiveBuffer* rb, const std::string& ch) {
      T msg;
      std::string err;
      const auto d = bridge::decodeAs(rb->data, rb->data_size, msg, err);
      if (d == bridge::Decoded::Ok) return f(msg);
      ++rejected_;
      ess::log::error(process_, ": rejected a message on ", ch, ": ", err);
      if (d == bridge::Decoded::Invalid && invalid) invalid(msg, err);
    };
    subs_.push_back(lcm_.subscribeFunction(channel, &Bus::dispatch, h.get()));
    channels_.push_back(channel);
    handlers_.push_back(std::move(h));
  }

  /// Encodes (validating first) and publishes; false (and a logged error) when `msg` is invalid.
  template <typename T>
  bool publish(const std::string& channel, const T& msg) {
    try {
      const auto buf = bridge::encode(msg);
      return lcm_.publish(channel, buf.data(), static_cast<unsigned>(buf.size())) == 0;
    } catch (const std::exception& e) {
      ess::log::error(process_, ": not publishing on ", channel, ": ", e.what());
      return false;
    }
  }

  /// Handles every message already waiting (non-blocking); returns how many.
  int drain() {
    int n = 0;
    while (lcm_.handleTimeout(0) > 0) ++n;
    deliverDue();
    return n;
  }

  /// Injects `f` from now on (none when it injects nothing); tests set it directly.
  void setFaults(const FaultConfig& f) {
    faults_.reset();
    held_.clear();
    if (f.any()) {
      faults_ = std::make_unique<FaultInjector>(f);
      ess::log::warn(process_, ": fault injection on (seed ", f.seed, ")");
    }
  }
  /// The injector, when faults are injected (else nullptr).
  FaultInjector* faults() { return faults_.get(); }
  const FaultInjector* faults() const { return faults_.get(); }
  /// Delivers the held messages whose time has come (the loops call it; so does every receive).
  void deliverDue() {
    while (!held_.empty() && held_.front().due_us <= steadyMicros()) {
      Held m = std::move(held_.front());
      held_.pop_front();
      lcm::ReceiveBuffer rb{m.data.data(), static_cast<std::uint32_t>(m.data.size()), m.recv_utime};
      guarded(m.channel, [&] { m.handler->fn(&rb, m.channel); });
    }
  }
  /// Milliseconds until the next held message is due (-1: none held): a loop's longest wait.
  int msUntilDue() const {
    if (held_.empty()) return -1;
    return static_cast<int>(std::max<std::int64_t>(0, (held_.front().due_us - steadyMicros() + 999) / 1000));
  }

  std::size_t rejected() const { return rejected_; }
  /// Every channel subscribed to through this bus (in order; tests prove what a process reads).
  const std::vector<std::string>& subscribedChannels() const { return channels_; }

  /// Runs `f` (a handler's work for `channel`) and catches every exception: it is logged with the
  /// channel (the first of a burst) and counted, and false returned. Every subscription runs
  /// under it: no exception escapes into LCM's C code (which would leave its buffers broken).
  template <typename F>
  bool guarded(const std::string& channel, F&& f) noexcept {
    try {
      f();
      if (!failing_.empty())
        if (auto it = failing_.find(channel); it != failing_.end()) it->second.end(process_, "failures of the handler of " + channel);
      return true;
    } catch (const std::exception& e) {
      failed(channel, e.what());
    } catch (...) {
      failed(channel, "an exception of an unknown type");
    }
    return false;
  }
  /// Exceptions caught by guarded() (every channel).
  std::size_t handlerErrors() const { return handler_errors_; }

  /// The process's work as its heartbeat judges it: `offered` counts the work that arrived
  /// (clock ticks), `handled` the work done (ticks followed and handled without an exception).
  struct Work {
    std::int64_t offered = 0, handled = 0;
  };
  Work& work() { return work_; }
  const Work& work() const { return work_; }

 private:
  struct Handler {
    Bus* bus = nullptr;
    std::function<void(const lcm::ReceiveBuffer*, const std::string&)> fn;
  };
  static void dispatch(const lcm::ReceiveBuffer* rb, const std::string& ch, Handler* h) {
    Bus& b = *h->bus;
    if (b.faults_ && !b.inject(rb, ch, h)) return;
    b.guarded(ch, [&] { h->fn(rb, ch); });
  }
  /// The faults' verdict on one received message: true to deliver it now (else dropped or held).
  bool inject(const lcm::ReceiveBuffer* rb, const std::string& ch, Handler* h);
  struct Held {
    Handler* handler = nullptr;
    std::string channel;
    std::vector<std::uint8_t> data;
    std::int64_t recv_utime = 0, due_us = 0;
  };
  void failed(const std::string& channel, const std::string& what) {
    ++handler_errors_;
    failing_[channel].hit(process_, "the handler of " + channel + " failed (going on): " + what);
  }

  lcm::LCM& lcm_;
  std::string process_;
  std::vector<lcm::Subscription*> subs_;
  std::vector<std::string> channels_;
  std::vector<std::unique_ptr<Handler>> handlers_;
  std::size_t rejected_ = 0, handler_errors_ = 0;
  std::map<std::string, Burst> failing_;
  Work work_;
  std::unique_ptr<FaultInjector> faults_;
  std::deque<Held> held_;          ///< delayed messages, in due order (one delay for all)
  std::int64_t mission_us_ = -1;   ///< the simulated time of the last SIM_CLOCK seen (-1: none)
  std::int64_t bus_start_us_ = steadyMicros();
};

/// The wall clock in microseconds since the epoch.
inline std::int64_t wallMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The key of the heartbeats' authentication (ESS_HEARTBEAT_KEY: 32 hex digits).
using HeartbeatKey = std::array<std::uint8_t, 16>;
/// ESS_HEARTBEAT_KEY from the environment (ess-launch gives each child its own), when well-formed.
std::optional<HeartbeatKey> heartbeatKeyFromEnv();
/// SipHash-2-4 (a keyed pseudo-random function) of `n` bytes under `key`.
std::uint64_t sipHash24(const HeartbeatKey& key, const void* data, std::size_t n);
/// The heartbeat's `auth`: sipHash24 of its LCM encoding with auth = 0. A host without the key
/// cannot compute it for a new seq (the launcher recomputes it to accept a heartbeat).
std::int64_t heartbeatAuth(const HeartbeatKey& key, const ess_msgs::heartbeat_t& m);

/// Publishes heartbeat_t on HEARTBEAT every `period_s` of wall time (poll() often): the pid, a
/// random token per start, the work done (Bus::work().handled) and, with ESS_HEARTBEAT_KEY, the
/// auth. When work was offered but none handled for `stall_s` wall seconds (the loop runs but
/// does nothing: every tick ignored or failing), the heartbeat says health FAILED, "stalled: ...".
class Heartbeat {
 public:
  Heartbeat(Bus& bus, std::string name, double period_s = 1.0, double stall_s = 10.0);
  /// Publishes when the period has passed since the last one (or `force`).
  void poll(std::int64_t sim_utime, const std::string& status, bool force = false);
  std::int64_t token() const { return token_; }
  /// As of the last published heartbeat.
  bool stalled() const { return stalled_; }

 private:
  Bus& bus_;
  std::string name_;
  std::int64_t period_us_, stall_us_, last_us_ = 0, seq_ = 0, token_ = 0;
  std::optional<HeartbeatKey> key_;
  Bus::Work seen_;                 ///< the work at the last progress (or idle)
  std::int64_t progress_us_ = 0;   ///< wall time of the last progress (or idle)
  bool stalled_ = false;
};

/// Where ess-nav, ess-controller and ess-teleop take their time from: the simulator's SIM_CLOCK
/// ticks, or the system's steady clock (the field, where no simulator publishes a clock).
enum class ClockSource { Sim, Wall };
const char* toString(ClockSource s);
/// "sim" or "wall"; throws std::invalid_argument naming the word otherwise.
ClockSource parseClockSource(const std::string& word);

/// A node's clock: the node reads it and passes the times into its algorithm classes (which never
/// read a clock); on_tick(utime, step_us) is called for every tick it follows.
class NodeTime {
 public:
  using TickFn = std::function<void(std::int64_t utime, std::int64_t step_us)>;
  virtual ~NodeTime() = default;
  virtual ClockSource source() const = 0;
  /// A time is known (the simulation clock: after its first tick; the wall clock: always).
  virtual bool started() const = 0;
  virtual std::int64_t nowUs() const = 0;
  /// The process's loop calls it between messages: the wall clock ticks here (the simulation
  /// clock ticks on SIM_CLOCK messages: nothing to do).
  virtual void poll() {}
};

/// The system's steady clock as a node's time (field deployment): poll() calls on_tick once
/// tick_us has passed since the last tick (once however many were missed: step_us says how long it
/// was). `now` is the clock read (default steadyMicros; tests inject their own). SIM_CLOCK is
/// never read.
class WallTime : public NodeTime {
 public:
  using NowFn = std::function<std::int64_t()>;
  WallTime(Bus& bus, TickFn on_tick, std::int64_t tick_us, NowFn now = {});
  ClockSource source() const override { return ClockSource::Wall; }
  bool started() const override { return true; }
  std::int64_t nowUs() const override { return now_(); }
  void poll() override;
  std::int64_t ticks() const { return ticks_; }
  std::int64_t tickUs() const { return tick_us_; }

 private:
  Bus& bus_;
  TickFn on_tick_;
  std::int64_t tick_us_;
  NowFn now_;
  std::int64_t last_us_ = 0, ticks_ = 0;
};

/// A node's clock source (declared once, in [clock]; the nodes get a copy).
struct NodeClockConfig {
  ClockSource source = ClockSource::Sim;
  std::int64_t wall_tick_us = 10000;  ///< the wall clock's tick period
  void checkValid() const;
};

/// A participant's view of the simulation clock: calls on_tick(utime, step_us) for every tick it
/// follows, then, in lockstep mode, acknowledges it on SIM_ACK. A tick may advance the time by
/// at most kMaxJumpSteps steps (lost ticks are tolerated); one that jumps further, goes back or
/// repeats is ignored (counted, logged once per burst), so that one forged SIM_CLOCK cannot move
/// every schedule to the year 33658. A new timeline (a clock that really restarted) is followed
/// once kConfirmTicks consecutive ignored ticks agree with each other. Ignored ticks are
/// acknowledged too, so that a restarted lockstep clock is not stalled while it is confirmed.
class SimTime : public NodeTime {
 public:
  static constexpr std::int64_t kMaxJumpSteps = 100;
  static constexpr int kConfirmTicks = 10;
  SimTime(Bus& bus, TickFn on_tick);
  ClockSource source() const override { return ClockSource::Sim; }
  bool started() const override { return started_; }
  std::int64_t nowUs() const override { return now_us_; }
  std::int64_t ticks() const { return ticks_; }
  /// Ticks ignored (jumps, ticks back, repeats).
  std::size_t ignoredTicks() const { return ignored_.total(); }

 private:
  void onClock(const ess_msgs::sim_clock_t& m);
  void follow(const ess_msgs::sim_clock_t& m, std::int64_t step_us);
  std::int64_t maxJumpUs() const;

  Bus& bus_;
  TickFn on_tick_;
  bool started_ = false;
  std::int64_t now_us_ = 0, ticks_ = 0, step_us_ = 0, tick_ = -1;
  /// The ignored ticks that agree with each other so far: their last time and tick, how many.
  struct Candidate {
    std::int64_t utime = 0, tick = 0;
    int count = 0;
  };
  std::optional<Candidate> candidate_;
  Burst ignored_;
};

/// The node's clock for `cfg`: SimTime (following SIM_CLOCK) or WallTime (`wall_now`: the clock
/// read, default the steady clock; tests inject theirs).
std::unique_ptr<NodeTime> makeNodeTime(Bus& bus, const NodeClockConfig& cfg, NodeTime::TickFn on_tick,
                                       WallTime::NowFn wall_now = {});

/// The simulation clock (one process publishes it; everyone follows).
struct SimClockConfig {
  double rate = 1.0;              ///< simulated s per wall s; 0: as fast as possible
  std::int64_t step_us = 10000;   ///< tick period, simulated microseconds (default 10 ms)
  bool lockstep = false;          ///< wait for every participant's ack before the next tick
  std::vector<std::string> participants;  ///< the processes that ack (lockstep)
  std::int64_t start_utime = 0;   ///< simulated time of the first tick
  double ack_timeout_s = 10.0;    ///< wall seconds to wait for the acks before warning and going on
  void checkValid() const;
};

class SimClock {
 public:
  SimClock(Bus& bus, SimClockConfig cfg);
  /// Publishes the next tick (at nowUs()), then advances nowUs() by step_us.
  void publishTick();
  /// All participants have acknowledged the last tick (always true when not lockstep).
  bool acked() const;
  /// The simulated time the next tick will carry.
  std::int64_t nowUs() const { return next_us_; }
  std::int64_t ticks() const { return tick_; }
  /// Runs until `keep_going()` is false or the simulated time reaches end_utime (< 0: forever):
  /// paces ticks by the rate (or as fast as possible / as fast as the acks come) and handles
  /// incoming messages between them. `between` is called after each tick (heartbeat etc.) and
  /// while it waits for acks. In lockstep a tick not yet acknowledged by every participant is
  /// sent again every kResendMs of wall time (the same tick: a participant that started after it,
  /// or lost it, acknowledges it; those that had it acknowledge the repeat too).
  void run(const std::function<bool()>& keep_going, std::int64_t end_utime = -1,
           const std::function<void()>& between = {});
  static constexpr int kResendMs = 250;

 private:
  Bus& bus_;
  SimClockConfig cfg_;
  std::int64_t next_us_, tick_ = 0, last_tick_ = -1;
  std::vector<std::string> acked_;
  std::optional<ess_msgs::sim_clock_t> last_msg_;
};

}  // namespace ess::nodes
