#include "process.hpp"

#include "ess/common/error.hpp"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <map>
#include <poll.h>
#include <random>
#include <sys/prctl.h>
#include <unistd.h>
#include <vector>

extern char** environ;

namespace ess::launch::detail {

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

void spawn(Proc& p, const std::string& lcm_url, const std::string& run_dir, const std::string& launch_id) {
  int out[2], err[2];
  if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0) throw IoError("pipe failed");
  std::vector<std::string> envs;
  std::map<std::string, std::string> env;
  for (char** e = environ; *e; ++e) {
    const std::string s = *e;
    const auto eq = s.find('=');
    if (eq != std::string::npos) env[s.substr(0, eq)] = s.substr(eq + 1);
  }
  env["LCM_DEFAULT_URL"] = lcm_url;
  env["ESS_PROCESS_NAME"] = p.spec.name;
  env["ESS_RUN_DIR"] = run_dir;
  env["ESS_LAUNCH_ID"] = launch_id;
  for (const auto& [k, v] : p.spec.env) env[k] = v;
  // The heartbeats' key of this start, after spec.env: no deploy file chooses it.
  std::random_device rd;
  for (std::size_t i = 0; i < p.hb_key.size(); i += 4) {
    const unsigned r = rd();
    for (std::size_t j = 0; j < 4; ++j) p.hb_key[i + j] = static_cast<std::uint8_t>(r >> (8 * j));
  }
  std::string hex;
  for (const auto b : p.hb_key) {
    char h[3];
    std::snprintf(h, sizeof h, "%02x", static_cast<unsigned>(b));
    hex += h;
  }
  env["ESS_HEARTBEAT_KEY"] = hex;
  for (const auto& [k, v] : env) envs.push_back(k + "=" + v);
  std::vector<char*> argv, envp;
  argv.push_back(const_cast<char*>(p.spec.command.c_str()));
  for (auto& a : p.spec.args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (auto& e : envs) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  if (!p.log.is_open()) p.log.open(run_dir + "/logs/" + p.spec.name + ".log", std::ios::app);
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
  p.failing = false;
  p.stop_requested = false;
}

void signalGroup(const Proc& p, int sig) {
  if (p.pid > 0) {
    if (kill(-p.pid, sig) != 0) kill(p.pid, sig);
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

}  // namespace ess::launch::detail
