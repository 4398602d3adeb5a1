#pragma once
// One supervised child process: its spec, its state in the supervisor, fork/exec into its own
// process group, and its stdout/stderr written line by line with UTC timestamps to its log file.

#include "ess/launch/deployment.hpp"

#include "ess/nodes/bus.hpp"

#include <sys/types.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <fstream>
#include <string>

namespace ess::launch::detail {

using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The wall clock as 2024-01-31T12:00:00.123Z.
std::string stamp();

enum class State { Waiting, Running, Backoff, Stopping, GaveUp, Stopped };

struct Proc {
  ProcessSpec spec;
  State state = State::Waiting;
  pid_t pid = -1;
  int out_fd = -1, err_fd = -1;
  std::string out_buf, err_buf;
  std::ofstream log;
  int restarts = 0;                            ///< in all
  std::deque<Clock::time_point> recent;        ///< restarts within spec.restart_window_s
  double delay_s = 0;
  Clock::time_point started{}, next_start{}, stop_sent{}, last_beat{};
  bool beat_seen = false, stop_requested = false, restart_after_stop = false;
  // The heartbeats of the current start (reset by spawn): its key (ESS_HEARTBEAT_KEY), the seq
  // and token of the last accepted one, since when it says FAILED (and why), the rejected ones.
  nodes::HeartbeatKey hb_key{};
  std::int64_t last_seq = 0, token = 0;
  bool failing = false;
  Clock::time_point failing_since{};
  std::string failing_status;
  nodes::Burst rejected;  ///< in all starts
};

/// Forks and executes p.spec in its own process group (killed with the launcher, stdin from
/// /dev/null, stdout/stderr to pipes), with the launcher's environment plus LCM_DEFAULT_URL,
/// ESS_PROCESS_NAME, ESS_RUN_DIR, p.spec.env and ESS_HEARTBEAT_KEY (a new random p.hb_key for
/// every start); opens run_dir/logs/<name>.log. Sets p Running.
void spawn(Proc& p, const std::string& lcm_url, const std::string& run_dir, const std::string& launch_id);

/// `sig` to p's process group (or p alone when the group is gone).
void signalGroup(const Proc& p, int sig);

/// Moves what p's pipes hold to its log, complete lines only unless `final` (then everything and
/// the pipes are closed).
void drainPipes(Proc& p, bool final);

}  // namespace ess::launch::detail
