#pragma once
// A temporary directory removed at the end of a test.

#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <sstream>
#include <fstream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace ess::test {

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("ess-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream o(path, std::ios::binary);
  o << text;
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The outcome of running one of the project's executables.
struct ToolRun {
  int status;
  std::string out, err;
};

/// Runs build/bin/`tool` with `args` (no standard input), capturing both streams in `scratch`.
inline ToolRun runTool(const std::string& tool, const std::string& args, const TempDir& scratch) {
  const std::string o = scratch / "stdout.txt", e = scratch / "stderr.txt";
  const std::string cmd = std::string(ESS_BIN_DIR) + "/" + tool + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(o), slurp(e)};
}

/// A parameter file `dir`/`name` that includes `source` (a params/*.ini of the repository, its own
/// @include lines made absolute) and overrides the given [section] keys: what a user does to try
/// other values without editing the committed file.
inline std::string paramsOverriding(const std::string& source, const std::string& dir, const std::string& name,
                                    const std::vector<std::tuple<std::string, std::string, std::string>>& overrides) {
  std::string text = slurp(source), base;
  const std::string src_dir = std::filesystem::path(source).parent_path().string();
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("@include ", 0) == 0 && line[9] != '/') line = "@include " + src_dir + "/" + line.substr(9);
    base += line + "\n";
  }
  const std::string base_path = dir + "/" + name + ".base";
  writeText(base_path, base);
  std::string top = "@include " + base_path + "\n";
  std::string section;
  for (const auto& [sec, key, value] : overrides) {
    if (sec != section) top += "[" + sec + "]\n";
    section = sec;
    top += key + " = " + value + "\n";
  }
  const std::string path = dir + "/" + name;
  writeText(path, top);
  return path;
}

/// Starts build/bin/`tool` with `args` in the background (stdout and stderr to `log`, default
/// signal dispositions: a shell's `&` would ignore SIGINT; its own process group); its pid, for
/// kill() and waitTool().
inline pid_t startTool(const std::string& tool, const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    signal(SIGINT, SIG_DFL);
    std::vector<std::string> argv{std::string(ESS_BIN_DIR) + "/" + tool};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

/// Waits for a startTool process; its exit status, or 128 + the signal that ended it, or -1 when it
/// still ran after `timeout_s` (its process group is then killed).
inline int waitTool(pid_t pid, double timeout_s = 600) {
  int status = 0;
  for (double waited = 0; waitpid(pid, &status, WNOHANG) != pid; waited += 0.02) {
    if (waited > timeout_s) {
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    usleep(20000);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// True when a `*.partial-*` entry (an uncommitted io::StagingDir) lies anywhere below `dir`.
inline bool hasPartialDir(const std::string& dir) {
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".partial-") != std::string::npos) return true;
  return false;
}

/// runTool under a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored): every write past
/// `max_file_bytes` fails with EFBIG, as on a full disk, while smaller files are written.
inline ToolRun runToolWithFileSizeLimit(const std::string& tool, const std::string& args, const TempDir& scratch,
                                        std::size_t max_file_bytes) {
  const std::string o = scratch / "stdout.txt", e = scratch / "stderr.txt";
  const std::string cmd = "trap '' XFSZ; exec prlimit --fsize=" + std::to_string(max_file_bytes) + " " +
                          std::string(ESS_BIN_DIR) + "/" + tool + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int rc = std::system(("sh -c \"" + cmd + "\"").c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(o), slurp(e)};
}

/// runTool in a private mount namespace where `full_dir` (created) is a tiny tmpfs that is already
/// full: any file written there fails with ENOSPC. Status 125 when the namespace or the mount is
/// impossible (not root): the caller skips.
inline ToolRun runToolWithFullDir(const std::string& tool, const std::string& args, const TempDir& scratch,
                                  const std::string& full_dir) {
  std::filesystem::create_directories(full_dir);
  const std::string o = scratch / "stdout.txt", e = scratch / "stderr.txt";
  const std::string inner = "mount --make-rprivate / && mount -t tmpfs -o size=64k tmpfs " + full_dir +
                            " || exit 125; head -c 1048576 /dev/zero > " + full_dir + "/fill 2>/dev/null; exec " +
                            std::string(ESS_BIN_DIR) + "/" + tool + " " + args;
  const std::string cmd = "unshare -m sh -c '" + inner + "' >" + o + " 2>" + e + " </dev/null";
  const int rc = std::system(cmd.c_str());
  const int status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return {status == 1 && slurp(e).find("unshare") == 0 ? 125 : status, slurp(o), slurp(e)};
}

}  // namespace ess::test
