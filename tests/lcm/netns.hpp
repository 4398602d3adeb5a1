#pragma once
// Multi-process LCM tests run in a forked child inside a private network namespace (loopback up,
// multicast routed on it), so that no test traffic leaves the namespace. The child reports its
// failed checks through a pipe; a machine that cannot unshare skips with the reason.

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <sched.h>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace ess::test {

/// The checks of a child (no gtest there): each failed one becomes a line of the report.
class Report {
 public:
  void check(bool ok, const std::string& what) {
    if (!ok) out_ << what << "\n";
  }
  std::string str() const { return out_.str(); }
  bool failed() const { return !out_.str().empty(); }

 private:
  std::ostringstream out_;
};

/// Runs `body` in a child process inside a fresh network namespace. Returns "" and sets
/// `skipped` when unshare is impossible (not root, no user namespaces), else the child's report.
inline std::string inPrivateNetns(const std::function<void(Report&)>& body, bool& skipped, std::string& skip_reason) {
  skipped = false;
  int fd[2];
  if (pipe(fd) != 0) return "pipe failed";
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    Report r;
    if (unshare(CLONE_NEWNET) != 0) {
      const std::string msg = std::string("SKIP unshare(CLONE_NEWNET): ") + std::strerror(errno);
      (void)!write(fd[1], msg.data(), msg.size());
      _exit(77);
    }
    if (std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") != 0) {
      const std::string msg = "SKIP cannot set up the loopback multicast route (ip)";
      (void)!write(fd[1], msg.data(), msg.size());
      _exit(77);
    }
    setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7667?ttl=0", 1);
    try {
      body(r);
    } catch (const std::exception& e) {
      r.check(false, std::string("exception: ") + e.what());
    }
    const std::string s = r.str();
    (void)!write(fd[1], s.data(), s.size());
    close(fd[1]);
    _exit(0);
  }
  close(fd[1]);
  std::string out;
  char b[4096];
  ssize_t n;
  while ((n = read(fd[0], b, sizeof b)) > 0) out.append(b, static_cast<std::size_t>(n));
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 77) {
    skipped = true;
    skip_reason = out;
    return "";
  }
  if (!WIFEXITED(status)) out += "the test child died (signal " + std::to_string(WTERMSIG(status)) + ")\n";
  return out;
}

#define ESS_IN_NETNS(...)                                                   \
  do {                                                                       \
    bool skipped_ = false;                                                   \
    std::string reason_;                                                     \
    const std::string report_ = ess::test::inPrivateNetns(__VA_ARGS__, skipped_, reason_); \
    if (skipped_) GTEST_SKIP() << reason_;                                   \
    EXPECT_EQ(report_, "");                                                  \
  } while (0)

}  // namespace ess::test
