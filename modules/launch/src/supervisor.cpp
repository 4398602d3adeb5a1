#include "ess/launch/supervisor.hpp"

#include "process.hpp"

#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/bus.hpp"

#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <fstream>
#include <poll.h>
#include <sstream>
#include <sys/wait.h>
#include <vector>

namespace ess::launch {
namespace fs = std::filesystem;

namespace {
using namespace detail;

const char* const kLogger = "lcm-logger";

// The recording of one lcm-logger start: RUN_DIR/lcm.log, then lcm.1.log, lcm.2.log, ... so that a
// restarted logger never writes over what an earlier one recorded.
std::string nextRecording(const std::string& run_dir) {
  std::string p = run_dir + "/lcm.log";
  for (int k = 1; fs::exists(p); ++k) p = run_dir + "/lcm." + std::to_string(k) + ".log";
  return p;
}

const char* stateName(State s) {
  switch (s) {
    case State::Waiting: return "waiting";
    case State::Running: return "running";
    case State::Backoff: return "backoff";
    case State::Stopping: return "stopping";
    case State::GaveUp: return "given_up";
    case State::Stopped: return "stopped";
  }
  return "?";
}

class Sheriff {
 public:
  Sheriff(const Deployment& d) : d_(d), resumed_(!d.launch_id.empty()), lcm_(d.lcm_url), bus_(lcm_, "ess-launch") {
    fs::create_directories(d_.run_dir + "/logs");
    log_.open(d_.run_dir + "/logs/ess-launch.log", std::ios::app);
    if (d_.launch_id.empty()) d_.launch_id = newLaunchId();
    io::writeFileAtomic(d_.run_dir + "/launch.id", d_.launch_id + "\n");
    if (d_.logger) {
      ProcessSpec l;
      l.name = kLogger;
      l.command = "lcm-logger";
      // No -f: the file is new at every start (nextRecording), and lcm-logger refuses to overwrite.
      l.args = {"-q", "--lcm-url=" + d_.lcm_url, "--channel=" + d_.logger_channels, ""};
      l.heartbeat = false;
      l.respawn = true;
      l.stop_signal = SIGINT;
      l.grace_s = 3;
      procs_.push_back(Proc{});
      procs_.back().spec = l;
    }
    for (const auto& p : d_.processes) {
      procs_.push_back(Proc{});
      procs_.back().spec = p;
    }
    if (!lcm_.good()) throw IoError("LCM " + d_.lcm_url + ": cannot start (heartbeats)");
    if (d_.faults.kill_period_s > 0) {
      kills_.emplace(d_.faults.kill_period_s, nodes::deriveSeed(d_.faults.seed, "ess-launch", 0));
      // The kills' time: the simulation clock when there is one (a heartbeat's time is a second
      // of wall time old), else the heartbeats'.
      bus_.subscribe<ess_msgs::sim_clock_t>(msgs::kSimClock, [this](const ess_msgs::sim_clock_t& m) {
        sim_s_ = std::max(sim_s_, static_cast<double>(m.utime) * 1e-6);
      });
    }
    bus_.subscribe<ess_msgs::heartbeat_t>(msgs::kHeartbeat, [this](const ess_msgs::heartbeat_t& h) {
      for (auto& p : procs_)
        if (p.spec.name == h.process && p.state == State::Running && h.pid == p.pid) onHeartbeat(p, h);
    });
  }

  int run(double for_s) {
    const auto t0 = Clock::now();
    say("", "deployment " + d_.name + " (" + d_.source + "), run directory " + d_.run_dir + ", LCM " + d_.lcm_url + ", launch " +
                d_.launch_id + (resumed_ ? " (resumed)" : ""));
    while (!nodes::stopRequested() && !ended_ && (for_s <= 0 || since(t0) < for_s)) {
      step();
      pump(100);
    }
    if (nodes::stopRequested()) say("", std::string("signal ") + strsignal(nodes::stopSignal()) + ": stopping everything");
    stopAll();
    writeStatus();
    if (d_.faults.any()) writeFaultsReport();
    for (const auto& p : procs_)
      if (p.restarts > 0) say(p.spec.name, "restarted " + std::to_string(p.restarts) + " times during the run");
    say("", "stopped");
    return gave_up_ ? kGaveUp : 0;
  }

 private:
  void say(const std::string& who, const std::string& msg) {
    const std::string line = stamp() + " ess-launch: " + (who.empty() ? "" : who + ": ") + msg;
    log_ << line << "\n";
    log_.flush();
    std::fprintf(stderr, "%s\n", line.c_str());
  }

  // A heartbeat of p's name and pid is p's only when authenticated under the key of this start,
  // newer than the last accepted one (no replay) and of the token of the first accepted one.
  void onHeartbeat(Proc& p, const ess_msgs::heartbeat_t& h) {
    const char* why = h.auth != nodes::heartbeatAuth(p.hb_key, h) ? "auth"
                      : p.beat_seen && h.seq <= p.last_seq      ? "seq not newer: a replay"
                      : p.beat_seen && h.token != p.token       ? "another token"
                                                                : nullptr;
    if (why) {
      p.rejected.hit("ess-launch", p.spec.name + ": heartbeat rejected (" + why + "), " +
                                       std::to_string(p.rejected.total() + 1) + " in all");
      return;
    }
    p.rejected.end("ess-launch", p.spec.name + " heartbeats rejected");
    if (!p.beat_seen) say(p.spec.name, "first heartbeat");
    p.beat_seen = true;
    p.last_seq = h.seq;
    p.token = h.token;
    p.last_beat = Clock::now();
    sim_s_ = std::max(sim_s_, static_cast<double>(h.utime) * 1e-6);
    const bool failing = h.health == h.FAILED;
    if (failing && !p.failing) p.failing_since = p.last_beat;
    p.failing = failing;
    p.failing_status = ess::log::sanitize(h.status, 200);  // logged as the reason: no control bytes
  }

  bool ready(const std::string& name) const {
    for (const auto& p : procs_)
      if (p.spec.name == name) return p.state == State::Running && (!p.spec.heartbeat || p.beat_seen);
    return false;
  }

  bool isLogger(const Proc& p) const { return d_.logger && &p == &procs_.front(); }
  // [faults]: each child gets the messages' faults under its own seed (per start).
  void giveFaults(Proc& p) {
    nodes::FaultConfig f = d_.faults;
    f.kill_period_s = 0;
    f.kill_processes.clear();
    p.spec.env.erase("ESS_FAULTS");
    if (!f.any()) return;
    f.seed = nodes::deriveSeed(d_.faults.seed, p.spec.name, p.restarts);
    p.spec.env["ESS_FAULTS"] = nodes::formatFaults(f);
  }
  // [faults] kill_period_s: at the schedule's simulated time (the newest heartbeat's), SIGKILL to
  // one running process, drawn among those it may kill; it is respawned as any crash.
  void maybeKill() {
    if (!kills_ || sim_s_ < kills_->next()) return;
    std::vector<Proc*> candidates;
    for (auto& p : procs_) {
      if (isLogger(p) || !p.spec.heartbeat || p.state != State::Running || !p.beat_seen) continue;
      const auto& only = d_.faults.kill_processes;
      if (!only.empty() && std::find(only.begin(), only.end(), p.spec.name) == only.end()) continue;
      candidates.push_back(&p);
    }
    const double at = kills_->next();
    const std::size_t pick = kills_->fire(candidates.size());
    Json k = {{"sim_s", sim_s_}, {"scheduled_sim_s", at}};
    if (candidates.empty()) {
      say("", "fault injection: no process to kill at simulated " + std::to_string(sim_s_) + " s");
      k["process"] = nullptr;
    } else {
      Proc& p = *candidates[pick];
      say(p.spec.name, "fault injection: SIGKILL to pid " + std::to_string(p.pid) + " at simulated " + std::to_string(sim_s_) + " s");
      k["process"] = p.spec.name;
      k["pid"] = p.pid;
      signalGroup(p, SIGKILL);
    }
    kill_log_.push_back(k);
  }
  // RUN_DIR/faults.json: what was asked, the kills, and each process start's counts (from
  // RUN_DIR/faults/*.json: a killed one's as of its last second).
  void writeFaultsReport() {
    Json r;
    Json cfg = Json::object();  // the effective [faults] keys (no comments)
    std::istringstream lines(nodes::formatFaults(d_.faults));
    for (std::string l; std::getline(lines, l);)
      if (const auto eq = l.find(" = "); !l.empty() && l[0] != '#' && l[0] != '[' && eq != std::string::npos) cfg[l.substr(0, eq)] = l.substr(eq + 3);
    r["config"] = cfg;
    r["kills"] = kill_log_;
    Json procs = Json::array();
    Json total = {{"received", 0}, {"dropped", 0},          {"delayed", 0},
                  {"blacked_out", 0}, {"scans_failed", 0}, {"obstacles_placed", 0}, {"markers_moved", 0}};
    Json events = Json::array();
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d_.run_dir + "/faults", ec))
      if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      try {
        Json j = Json::parse(io::readFile(f.string()));
        for (auto& [k, v] : total.items()) v = v.get<std::uint64_t>() + j.at("total").value(k, std::uint64_t{0});
        for (const auto& e : j.value("events", Json::array())) {
          Json ev = e;
          ev["process"] = j.value("process", "");
          events.push_back(ev);
        }
        j["file"] = f.filename().string();
        procs.push_back(j);
      } catch (const std::exception& e) {
        say("", "faults report: skipping " + f.string() + ": " + e.what());
      }
    }
    r["total"] = total;
    r["events"] = events;  // the world's faults as they took effect (an obstacle placed, a marker moved)
    r["processes"] = procs;
    auto n = [&](const char* k) { return std::to_string(total[k].get<std::uint64_t>()); };
    try {
      io::writeFileAtomic(d_.run_dir + "/faults.json", r.dump(2) + "\n");
      say("", "faults injected: " + std::to_string(kill_log_.size()) + " kills; messages dropped " + n("dropped") + ", delayed " +
                  n("delayed") + ", blacked out " + n("blacked_out") + " of " + n("received") + " received; scans failed " +
                  n("scans_failed") + "; obstacles placed " + n("obstacles_placed") + ", markers moved " + n("markers_moved") +
                  " (RUN_DIR/faults.json)");
    } catch (const std::exception& e) {
      say("", std::string("cannot write faults.json: ") + e.what());
    }
  }

  void start(Proc& p) {
    if (!isLogger(p)) giveFaults(p);
    if (isLogger(p)) {
      p.spec.args.back() = recording_ = nextRecording(d_.run_dir);
      if (p.restarts > 0) say(p.spec.name, "recording to " + recording_ + " (the earlier recordings are kept)");
    }
    spawn(p, d_.lcm_url, d_.run_dir, d_.launch_id);
    std::string cmd = p.spec.command;
    for (const auto& a : p.spec.args) cmd += " " + a;
    say(p.spec.name, "started pid " + std::to_string(p.pid) + ": " + cmd);
    writeStatus();
  }

  // RUN_DIR/status.ini, rewritten (atomically) on every start and exit: each process's state,
  // pid, restarts in all and within its restart window; the logger's current recording.
  void writeStatus() {
    std::ostringstream s;
    s << "# ess-launch status of deployment " << d_.name << ", " << stamp() << " (rewritten on every change)\n";
    for (const auto& p : procs_) {
      s << "[" << p.spec.name << "]\nstate = " << stateName(p.state) << "\npid = " << p.pid << "\nrestarts = " << p.restarts
        << "\nrecent_restarts = " << p.recent.size() << "\nrejected_heartbeats = " << p.rejected.total() << "\n";
      if (isLogger(p)) s << "file = " << recording_ << "\n";
    }
    try {
      io::writeFileAtomic(d_.run_dir + "/status.ini", s.str());
    } catch (const std::exception& e) {
      if (!status_failed_) say("", std::string("cannot write the status file: ") + e.what());
      status_failed_ = true;
    }
  }

  void requestStop(Proc& p, const std::string& why, bool restart) {
    if (p.state != State::Running) return;
    say(p.spec.name, why + ": sending " + strsignal(p.spec.stop_signal));
    signalGroup(p, p.spec.stop_signal);
    p.state = State::Stopping;
    p.stop_sent = Clock::now();
    p.restart_after_stop = restart;
  }

  void onExit(Proc& p, int status) {
    drainPipes(p, true);
    std::string how = WIFEXITED(status) ? "exited with status " + std::to_string(WEXITSTATUS(status))
                                        : std::string("killed by ") + strsignal(WTERMSIG(status));
    // The group may hold children of the process: end them too.
    kill(-p.pid, SIGKILL);
    p.pid = -1;
    const bool was_stopping = p.state == State::Stopping;
    const bool restart = !stopping_all_ && (!was_stopping || p.restart_after_stop) && p.spec.respawn;
    if (stopping_all_ || (was_stopping && !p.restart_after_stop)) {
      p.state = State::Stopped;
      say(p.spec.name, how);
      writeStatus();
      return;
    }
    if (p.spec.ends_deployment && !was_stopping && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      p.state = State::Stopped;
      ended_ = true;
      say(p.spec.name, how + ": it ends the deployment (ends_deployment): stopping everything");
      writeStatus();
      return;
    }
    if (!restart) {
      p.state = State::Stopped;
      say(p.spec.name, how + " (no respawn)");
      writeStatus();
      return;
    }
    // Restarts decay: only those within the window count towards max_restarts.
    while (!p.recent.empty() && since(p.recent.front()) > p.spec.restart_window_s) p.recent.pop_front();
    char b[160];
    if (static_cast<int>(p.recent.size()) >= p.spec.max_restarts) {
      p.state = State::GaveUp;
      gave_up_ = true;
      std::snprintf(b, sizeof b, "; restarted %zu times in the last %g s already: giving up", p.recent.size(),
                    p.spec.restart_window_s);
      say(p.spec.name, how + b);
      if (p.spec.required) {
        say(p.spec.name, "a required process is given up: the deployment cannot go on; stopping everything");
        ended_ = true;
      }
      writeStatus();
      return;
    }
    if (since(p.started) >= p.spec.stable_s) p.delay_s = 0;
    p.delay_s = p.delay_s <= 0 ? p.spec.respawn_delay_s : std::min(p.spec.respawn_delay_max_s, 2 * p.delay_s);
    ++p.restarts;
    p.recent.push_back(Clock::now());
    p.state = State::Backoff;
    p.next_start = Clock::now() + std::chrono::microseconds(static_cast<long long>(p.delay_s * 1e6));
    std::snprintf(b, sizeof b, "; restart %zu/%d in %.1f s", p.recent.size(), p.spec.max_restarts, p.delay_s);
    std::string msg = how + b;
    if (p.restarts != static_cast<int>(p.recent.size())) msg += " (" + std::to_string(p.restarts) + " in all)";
    say(p.spec.name, msg);
    writeStatus();
  }

  void step() {
    int status = 0;
    pid_t pid;
    while ((pid = waitpid(-1, &status, WNOHANG)) > 0)
      for (auto& p : procs_)
        if (p.pid == pid) onExit(p, status);
    for (auto& p : procs_) {
      switch (p.state) {
        case State::Waiting:
          if (std::all_of(p.spec.depends.begin(), p.spec.depends.end(), [&](const std::string& n) { return ready(n); })) start(p);
          break;
        case State::Backoff:
          if (Clock::now() >= p.next_start) start(p);
          break;
        case State::Running:
          if (p.spec.heartbeat) {
            if (!p.beat_seen && since(p.started) > p.spec.startup_timeout_s)
              requestStop(p, "no heartbeat within " + std::to_string(p.spec.startup_timeout_s) + " s", true);
            else if (p.beat_seen && since(p.last_beat) > p.spec.heartbeat_timeout_s)
              requestStop(p, "heartbeat silent for " + std::to_string(since(p.last_beat)) + " s", true);
            else if (p.failing && since(p.failing_since) > p.spec.heartbeat_timeout_s)  // FAILED: as silent
              requestStop(p, p.failing_status.rfind("stalled", 0) == 0 ? p.failing_status : "stalled: " + p.failing_status, true);
          }
          break;
        case State::Stopping:
          if (since(p.stop_sent) > p.spec.grace_s) {
            say(p.spec.name, "still running after the grace time: SIGKILL");
            signalGroup(p, SIGKILL);
            p.stop_sent = Clock::now() + std::chrono::hours(1);  // once
          }
          break;
        default:
          break;
      }
    }
    maybeKill();
  }

  void pump(int timeout_ms) {
    std::vector<pollfd> fds;
    const int lfd = lcm_.getFileno();
    fds.push_back({lfd, POLLIN, 0});
    for (auto& p : procs_) {
      if (p.out_fd >= 0) fds.push_back({p.out_fd, POLLIN, 0});
      if (p.err_fd >= 0) fds.push_back({p.err_fd, POLLIN, 0});
    }
    const int n = poll(fds.data(), fds.size(), timeout_ms);
    if (n <= 0) return;
    if (fds[0].revents & POLLIN)
      for (int k = 0; k < 1000 && lcm_.handleTimeout(0) > 0; ++k) {}  // what is waiting (SIM_CLOCK can be many)
    for (auto& p : procs_) drainPipes(p, false);
  }

  void stopAll() {
    stopping_all_ = true;
    // Reverse start order; the logger (first) last.
    for (auto it = procs_.rbegin(); it != procs_.rend(); ++it) {
      Proc& p = *it;
      if (p.state == State::Running) {
        say(p.spec.name, std::string("stopping: ") + strsignal(p.spec.stop_signal));
        signalGroup(p, p.spec.stop_signal);
        p.state = State::Stopping;
        p.stop_sent = Clock::now();
      } else if (p.state != State::Stopping) {
        p.state = State::Stopped;
        continue;
      }
      while (p.pid > 0) {
        int status = 0;
        const pid_t r = waitpid(p.pid, &status, WNOHANG);
        if (r == p.pid) {
          onExit(p, status);
          break;
        }
        if (since(p.stop_sent) > p.spec.grace_s) {
          say(p.spec.name, "still running after the grace time: SIGKILL");
          signalGroup(p, SIGKILL);
          p.stop_sent = Clock::now() + std::chrono::hours(1);
        }
        pump(20);
      }
    }
    // Reap anything left (none expected).
    while (waitpid(-1, nullptr, WNOHANG) > 0) {}
  }

  Deployment d_;
  bool resumed_ = false;  // a --resume launch: the run's launch id
  lcm::LCM lcm_;
  nodes::Bus bus_;
  std::vector<Proc> procs_;
  std::ofstream log_;
  std::string recording_;  ///< the logger's current file
  bool stopping_all_ = false, gave_up_ = false, status_failed_ = false, ended_ = false;
  std::optional<nodes::KillSchedule> kills_;
  double sim_s_ = -1;  ///< the newest simulated time a heartbeat gave
  Json kill_log_ = Json::array();
};

}  // namespace

int run(const Deployment& d, double for_s) {
  nodes::installStopSignals();  // SIGINT/SIGTERM stop everything; SIGPIPE ignored
  Sheriff s(d);
  return s.run(for_s);
}

}  // namespace ess::launch
