#include "launcher.hpp"

#include "ess/common/error.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/ini.hpp"

#include <ess_msgs/heartbeat_t.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <poll.h>
#include <set>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace ess::launch {
namespace fs = std::filesystem;

namespace {

std::vector<std::string> splitWords(const std::string& s) {
  // Words separated by white space; '...' or "..." keep spaces; no other shell syntax.
  std::vector<std::string> out;
  std::string w;
  bool in = false;
  char q = 0;
  for (char c : s) {
    if (q) {
      if (c == q) q = 0; else w += c;
    } else if (c == '\'' || c == '"') {
      q = c;
      in = true;
    } else if (c == ' ' || c == '\t') {
      if (in) out.push_back(w);
      w.clear();
      in = false;
    } else {
      w += c;
      in = true;
    }
  }
  if (in) out.push_back(w);
  return out;
}

std::string expand(const std::string& s, const std::map<std::string, std::string>& vars, const std::string& where) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '$' && i + 1 < s.size() && s[i + 1] == '(') {
      const auto e = s.find(')', i);
      if (e == std::string::npos) throw ParseError(where, 0, "unterminated $( in '" + s + "'");
      const std::string k = s.substr(i + 2, e - i - 2);
      const auto it = vars.find(k);
      if (it == vars.end()) throw ParseError(where, 0, "unknown variable $(" + k + ") in '" + s + "'");
      out += it->second;
      i = e;
    } else {
      out += s[i];
    }
  }
  return out;
}

int signalByName(const std::string& n, const nodes::Ini& ini, const std::string& sec) {
  static const std::map<std::string, int> k = {{"SIGTERM", SIGTERM}, {"SIGINT", SIGINT}, {"SIGKILL", SIGKILL},
                                               {"SIGHUP", SIGHUP}, {"SIGQUIT", SIGQUIT}, {"SIGUSR1", SIGUSR1}};
  const auto it = k.find(n);
  if (it == k.end()) ini.fail(sec, "stop_signal", n, "one of SIGTERM, SIGINT, SIGKILL, SIGHUP, SIGQUIT, SIGUSR1");
  return it->second;
}

std::string stamp() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[80];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return b;
}

std::atomic<int> g_signal{0};
void onSignal(int s) { g_signal = s; }

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

Deployment readDeployment(const std::string& path, const std::map<std::string, std::string>& overrides,
                          const std::string& run_dir_override) {
  const nodes::Ini ini(path);
  Deployment d;
  d.source = fs::absolute(path).lexically_normal().string();
  d.name = ini.string("deploy", "name", fs::path(path).stem().string());
  std::map<std::string, std::string> vars;
  // $(root): the repository (the deployment file is <root>/params/deploy/x.ini by default).
  d.root = ini.string("deploy", "root", "");
  d.root = d.root.empty() ? fs::path(d.source).parent_path().parent_path().parent_path().string()
                          : fs::absolute(fs::path(d.source).parent_path() / d.root).lexically_normal().string();
  vars["root"] = d.root;
  vars["deploy_dir"] = fs::path(d.source).parent_path().string();
  for (const auto& k : ini.keys("vars")) vars[k] = ini.string("vars", k, "");
  for (const auto& [k, v] : overrides) vars[k] = v;
  vars["bin"] = vars.count("bin") ? vars["bin"] : d.root + "/build/bin";
  char ts[32];
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  std::strftime(ts, sizeof ts, "%Y%m%d-%H%M%S", &tm);
  d.run_dir = run_dir_override.empty() ? d.root + "/runs/" + d.name + "-" + ts : run_dir_override;
  d.run_dir = fs::absolute(d.run_dir).lexically_normal().string();
  vars["run_dir"] = d.run_dir;
  for (auto& [k, v] : vars) v = expand(v, vars, d.source + " [vars] " + k);
  // LCM_DEFAULT_URL wins (the environment says where the bus is), then the file, then the default.
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  d.lcm_url = (env_url && *env_url) ? std::string(env_url) : expand(ini.string("deploy", "lcm_url", msgs::kDefaultUrl), vars, d.source);
  d.logger = ini.boolean("deploy", "logger", true);
  d.logger_channels = ini.string("deploy", "logger_channels", ".*");
  const auto names = ini.list("deploy", "processes");
  if (names.empty()) ini.fail("deploy", "processes", "", "a list of process sections");
  std::set<std::string> seen;
  std::vector<ProcessSpec> specs;
  for (const auto& n : names) {
    if (!ini.hasSection(n)) ini.fail("deploy", "processes", n, "the name of a section of the file");
    if (!seen.insert(n).second) ini.fail("deploy", "processes", n, "listed once");
    if (!ini.boolean(n, "enabled", true)) continue;
    const std::string where = d.source + " [" + n + "]";
    ProcessSpec p;
    p.name = n;
    p.command = expand(ini.string(n, "command", ""), vars, where);
    if (p.command.empty()) ini.fail(n, "command", "", "an executable");
    if (p.command.find('/') != std::string::npos && fs::path(p.command).is_relative()) p.command = d.root + "/" + p.command;
    for (const auto& w : splitWords(ini.string(n, "args", ""))) p.args.push_back(expand(w, vars, where));
    for (const auto& w : splitWords(ini.string(n, "env", ""))) {
      const auto eq = w.find('=');
      if (eq == std::string::npos || eq == 0) ini.fail(n, "env", w, "KEY=VALUE words");
      p.env[w.substr(0, eq)] = expand(w.substr(eq + 1), vars, where);
    }
    p.depends = ini.list(n, "depends");
    p.respawn = ini.boolean(n, "respawn", p.respawn);
    p.respawn_delay_s = ini.number(n, "respawn_delay_s", p.respawn_delay_s);
    p.respawn_delay_max_s = ini.number(n, "respawn_delay_max_s", p.respawn_delay_max_s);
    p.max_restarts = static_cast<int>(ini.count(n, "max_restarts", static_cast<std::uint64_t>(p.max_restarts)));
    p.stable_s = ini.number(n, "stable_s", p.stable_s);
    p.stop_signal = signalByName(ini.string(n, "stop_signal", "SIGTERM"), ini, n);
    p.grace_s = ini.number(n, "grace_s", p.grace_s);
    p.heartbeat = ini.boolean(n, "heartbeat", p.heartbeat);
    p.heartbeat_timeout_s = ini.number(n, "heartbeat_timeout_s", p.heartbeat_timeout_s);
    p.startup_timeout_s = ini.number(n, "startup_timeout_s", p.startup_timeout_s);
    if (p.respawn_delay_s < 0 || p.grace_s < 0 || p.heartbeat_timeout_s <= 0 || p.startup_timeout_s <= 0)
      ini.fail(n, "respawn_delay_s/grace_s/heartbeat_timeout_s", "", "non-negative (timeouts positive)");
    specs.push_back(p);
  }
  // Dependencies first (stable topological order by the listed order); a cycle or an unknown
  // name is an error.
  std::set<std::string> enabled;
  for (const auto& p : specs) enabled.insert(p.name);
  for (const auto& p : specs)
    for (const auto& dep : p.depends)
      if (!enabled.count(dep)) ini.fail(p.name, "depends", dep, "an enabled process of this deployment");
  std::set<std::string> placed;
  while (d.processes.size() < specs.size()) {
    bool progress = false;
    for (const auto& p : specs) {
      if (placed.count(p.name)) continue;
      if (std::all_of(p.depends.begin(), p.depends.end(), [&](const std::string& x) { return placed.count(x) != 0; })) {
        d.processes.push_back(p);
        placed.insert(p.name);
        progress = true;
      }
    }
    if (!progress) ini.fail("deploy", "processes", "", "free of dependency cycles");
  }
  return d;
}

namespace {

enum class State { Waiting, Running, Backoff, Stopping, GaveUp, Stopped };

struct Proc {
  ProcessSpec spec;
  State state = State::Waiting;
  pid_t pid = -1;
  int out_fd = -1, err_fd = -1;
  std::string out_buf, err_buf;
  std::ofstream log;
  int restarts = 0;
  double delay_s = 0;
  Clock::time_point started{}, next_start{}, stop_sent{}, last_beat{};
  bool beat_seen = false, stop_requested = false, restart_after_stop = false;
};

class Sheriff {
 public:
  Sheriff(const Deployment& d) : d_(d), lcm_(d.lcm_url), bus_(lcm_, "ess-launch") {
    fs::create_directories(d_.run_dir + "/logs");
    log_.open(d_.run_dir + "/logs/ess-launch.log", std::ios::app);
    if (d_.logger) {
      ProcessSpec l;
      l.name = "lcm-logger";
      l.command = "lcm-logger";
      l.args = {"-q", "-f", "--lcm-url=" + d_.lcm_url, "--channel=" + d_.logger_channels, d_.run_dir + "/lcm.log"};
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
    bus_.subscribe<ess_msgs::heartbeat_t>(msgs::kHeartbeat, [this](const ess_msgs::heartbeat_t& h) {
      for (auto& p : procs_)
        if (p.spec.name == h.process && p.state == State::Running && h.pid == p.pid) {
          if (!p.beat_seen) say("", p.spec.name + ": first heartbeat");
          p.beat_seen = true;
          p.last_beat = Clock::now();
        }
    });
  }

  int run(double for_s) {
    const auto t0 = Clock::now();
    say("", "deployment " + d_.name + " (" + d_.source + "), run directory " + d_.run_dir + ", LCM " + d_.lcm_url);
    while (g_signal == 0 && (for_s <= 0 || since(t0) < for_s)) {
      step();
      pump(100);
    }
    if (g_signal) say("", std::string("signal ") + strsignal(g_signal) + ": stopping everything");
    stopAll();
    say("", "stopped");
    return gave_up_ ? 3 : 0;
  }

 private:
  void say(const std::string& who, const std::string& msg) {
    const std::string line = stamp() + " ess-launch: " + (who.empty() ? "" : who + ": ") + msg;
    log_ << line << "\n";
    log_.flush();
    std::fprintf(stderr, "%s\n", line.c_str());
  }

  bool ready(const std::string& name) const {
    for (const auto& p : procs_)
      if (p.spec.name == name) return p.state == State::Running && (!p.spec.heartbeat || p.beat_seen);
    return false;
  }

  void start(Proc& p) {
    int out[2], err[2];
    if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0) throw IoError("pipe failed");
    std::vector<std::string> envs;
    std::map<std::string, std::string> env;
    for (char** e = environ; *e; ++e) {
      const std::string s = *e;
      const auto eq = s.find('=');
      if (eq != std::string::npos) env[s.substr(0, eq)] = s.substr(eq + 1);
    }
    env["LCM_DEFAULT_URL"] = d_.lcm_url;
    env["ESS_PROCESS_NAME"] = p.spec.name;
    env["ESS_RUN_DIR"] = d_.run_dir;
    for (const auto& [k, v] : p.spec.env) env[k] = v;
    for (const auto& [k, v] : env) envs.push_back(k + "=" + v);
    std::vector<char*> argv, envp;
    argv.push_back(const_cast<char*>(p.spec.command.c_str()));
    for (auto& a : p.spec.args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    for (auto& e : envs) envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);
    if (!p.log.is_open()) p.log.open(d_.run_dir + "/logs/" + p.spec.name + ".log", std::ios::app);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) throw IoError("fork failed");
    if (pid == 0) {
      // Child: its own process group (the stop signal reaches its children too), killed when the
      // launcher dies, standard streams to the pipes, no stdin.
      setpgid(0, 0);
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      const int devnull = open("/dev/null", O_RDONLY);
      dup2(devnull, 0);
      dup2(out[1], 1);
      dup2(err[1], 2);
      struct sigaction sa {};
      sa.sa_handler = SIG_DFL;
      sigaction(SIGINT, &sa, nullptr);
      sigaction(SIGTERM, &sa, nullptr);
      sigaction(SIGPIPE, &sa, nullptr);
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      execvpe(argv[0], argv.data(), envp.data());
      std::fprintf(stderr, "ess-launch: cannot execute %s: %s\n", argv[0], std::strerror(errno));
      _exit(127);
    }
    setpgid(pid, pid);
    close(out[1]);
    close(err[1]);
    p.pid = pid;
    p.out_fd = out[0];
    p.err_fd = err[0];
    p.state = State::Running;
    p.started = Clock::now();
    p.beat_seen = false;
    p.stop_requested = false;
    std::string cmd = p.spec.command;
    for (const auto& a : p.spec.args) cmd += " " + a;
    say(p.spec.name, "started pid " + std::to_string(pid) + ": " + cmd);
  }

  void signalGroup(Proc& p, int sig) {
    if (p.pid > 0) {
      if (kill(-p.pid, sig) != 0) kill(p.pid, sig);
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
      return;
    }
    if (!restart) {
      p.state = State::Stopped;
      say(p.spec.name, how + " (no respawn)");
      return;
    }
    if (p.restarts >= p.spec.max_restarts) {
      p.state = State::GaveUp;
      gave_up_ = true;
      say(p.spec.name, how + "; restarted " + std::to_string(p.restarts) + " times already: giving up");
      return;
    }
    if (since(p.started) >= p.spec.stable_s) p.delay_s = 0;
    p.delay_s = p.delay_s <= 0 ? p.spec.respawn_delay_s : std::min(p.spec.respawn_delay_max_s, 2 * p.delay_s);
    ++p.restarts;
    p.state = State::Backoff;
    p.next_start = Clock::now() + std::chrono::microseconds(static_cast<long long>(p.delay_s * 1e6));
    char b[64];
    std::snprintf(b, sizeof b, "; restart %d/%d in %.1f s", p.restarts, p.spec.max_restarts, p.delay_s);
    say(p.spec.name, how + b);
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
  }

  void drainPipes(Proc& p, bool final) {
    for (int k = 0; k < 2; ++k) {
      int& fd = k == 0 ? p.out_fd : p.err_fd;
      std::string& buf = k == 0 ? p.out_buf : p.err_buf;
      if (fd < 0) continue;
      char b[4096];
      for (;;) {
        pollfd pf{fd, POLLIN, 0};
        if (poll(&pf, 1, 0) <= 0) break;
        const ssize_t n = read(fd, b, sizeof b);
        if (n <= 0) {
          close(fd);
          fd = -1;
          break;
        }
        buf.append(b, static_cast<std::size_t>(n));
      }
      std::size_t nl;
      while ((nl = buf.find('\n')) != std::string::npos) {
        p.log << stamp() << (k == 0 ? " [out] " : " [err] ") << buf.substr(0, nl) << "\n";
        buf.erase(0, nl + 1);
      }
      if (final && !buf.empty()) {
        p.log << stamp() << (k == 0 ? " [out] " : " [err] ") << buf << "\n";
        buf.clear();
      }
      if (final && fd >= 0) {
        close(fd);
        fd = -1;
      }
    }
    p.log.flush();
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
    if (fds[0].revents & POLLIN) lcm_.handleTimeout(0);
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

  const Deployment& d_;
  lcm::LCM lcm_;
  nodes::Bus bus_;
  std::vector<Proc> procs_;
  std::ofstream log_;
  bool stopping_all_ = false, gave_up_ = false;
};

}  // namespace

int run(const Deployment& d, double for_s) {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  Sheriff s(d);
  return s.run(for_s);
}

}  // namespace ess::launch
