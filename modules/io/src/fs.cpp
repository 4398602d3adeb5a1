#include "ess/io/fs.hpp"

#include "ess/common/error.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::io {
namespace {

// --- Removal of the staging directories from a signal handler -------------------------------
// Only async-signal-safe calls: openat, getdents64, unlinkat, lseek, close. The registry is a
// fixed table of paths; a slot is published (flag set) after its path is written.

constexpr int kSlots = 16;
constexpr std::size_t kPathMax = 4096;
char g_paths[kSlots][kPathMax];
std::atomic<bool> g_claimed[kSlots];  // owned by a StagingDir
std::atomic<bool> g_used[kSlots];     // its path is complete: the handler removes it

int registerStaging(const std::string& path) {
  if (path.size() >= kPathMax) return -1;
  for (int k = 0; k < kSlots; ++k) {
    bool expected = false;
    if (!g_claimed[k].compare_exchange_strong(expected, true)) continue;
    std::memcpy(g_paths[k], path.c_str(), path.size() + 1);
    g_used[k] = true;
    return k;
  }
  return -1;
}

void unregisterStaging(int slot) {
  if (slot < 0) return;
  g_used[slot] = false;
  g_claimed[slot] = false;
}

struct LinuxDirent64 {
  std::uint64_t d_ino;
  std::int64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[1];
};

// Removes `name` (relative to `parent_fd`) with everything below it; depth-limited.
void removeTreeAt(int parent_fd, const char* name, int depth) {
  if (unlinkat(parent_fd, name, 0) == 0 || depth > 32) return;
  const int fd = openat(parent_fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return;
  alignas(8) char buf[4096];
  for (bool removed = true; removed;) {  // entries removed while listing may be skipped: list again
    removed = false;
    lseek(fd, 0, SEEK_SET);
    for (;;) {
      const long n = syscall(SYS_getdents64, fd, buf, sizeof buf);
      if (n <= 0) break;
      for (long off = 0; off < n;) {
        const auto* d = reinterpret_cast<const LinuxDirent64*>(buf + off);
        off += d->d_reclen;
        if (std::strcmp(d->d_name, ".") == 0 || std::strcmp(d->d_name, "..") == 0) continue;
        if (d->d_type == DT_DIR) removeTreeAt(fd, d->d_name, depth + 1);
        else unlinkat(fd, d->d_name, 0);
        removed = true;
      }
    }
  }
  close(fd);
  unlinkat(parent_fd, name, AT_REMOVEDIR);
}

extern "C" void onStopSignal(int sig) {
  // Other threads may still be writing into the tree: remove it again until it is gone (bounded).
  for (int k = 0; k < kSlots; ++k)
    for (int attempt = 0; g_used[k] && attempt < 50; ++attempt) {
      removeTreeAt(AT_FDCWD, g_paths[k], 0);
      if (faccessat(AT_FDCWD, g_paths[k], F_OK, AT_SYMLINK_NOFOLLOW) != 0) break;
    }
  signal(sig, SIG_DFL);
  raise(sig);
}

// The absolute path with symbolic links resolved as far as it exists, without a trailing '/'.
fs::path resolved(const std::string& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) r = fs::absolute(p);
  r = r.lexically_normal();
  if (r.has_relative_path() && r.filename().empty()) r = r.parent_path();
  return r;
}

// True when `inner` is `outer` or lies below it (whole components).
bool within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i)
    if (i == inner.end() || *i != *o) return false;
  return true;
}

// `<final>.partial-<pid>` directories of processes that no longer exist.
void removeStalePartials(const std::string& final_path) {
  const fs::path f(final_path);
  const fs::path parent = f.parent_path().empty() ? fs::path(".") : f.parent_path();
  const std::string prefix = f.filename().string() + ".partial-";
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.size() <= prefix.size() || n.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = n.substr(prefix.size());
    if (digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}

}  // namespace

void useHugePageMalloc(char** argv) {
  const char* off = std::getenv("ESS_HUGEPAGES");
  if (off && std::string(off) == "0") return;
  const char* cur = std::getenv("GLIBC_TUNABLES");
  std::string t = cur ? cur : "";
  if (t.find("glibc.malloc.hugetlb") != std::string::npos) return;  // set (by us or the user): once only
  std::ifstream mode("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  if (!std::getline(mode, line) || line.find("[madvise]") == std::string::npos) return;
  t += (t.empty() ? "" : ":");
  t += "glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", t.c_str(), 1) != 0) return;
  // By its real path, not /proc/self/exe, so that ps and pgrep still show the tool's name.
  char self[4096];
  const ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  if (len > 0) {
    self[len] = '\0';
    execv(self, argv);
  }
  unsetenv("GLIBC_TUNABLES");  // the exec failed: carry on without
  if (cur) setenv("GLIBC_TUNABLES", cur, 1);
}

void removeStagingOnSignals() {
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &sa, nullptr);
}

StagingDir::StagingDir(std::string final_path, bool overwrite)
    : final_(std::move(final_path)), overwrite_(overwrite) {
  while (final_.size() > 1 && final_.back() == '/') final_.pop_back();
  if (fs::exists(final_) && !overwrite_)
    throw IoError(final_ + ": already exists (use --force to replace it)");
  const fs::path parent = fs::path(final_).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  removeStalePartials(final_);
  tmp_ = final_ + ".partial-" + std::to_string(::getpid());
  fs::remove_all(tmp_, ec);
  // Registered before it exists: a stop signal arriving right after the mkdir still removes it.
  slot_ = registerStaging(fs::absolute(tmp_).string());
  if (!fs::create_directories(tmp_, ec) || ec) {
    unregisterStaging(slot_);
    throw IoError(tmp_ + ": cannot create directory: " + ec.message());
  }
}

StagingDir::~StagingDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  unregisterStaging(slot_);
}

void StagingDir::commit() {
  std::error_code ec;
  std::string old;
  if (fs::exists(final_)) {
    if (!overwrite_) throw IoError(final_ + ": already exists");
    old = final_ + ".old-" + std::to_string(::getpid());
    fs::rename(final_, old, ec);
    if (ec) throw IoError(final_ + ": cannot move the old directory aside: " + ec.message());
  }
  fs::rename(tmp_, final_, ec);
  if (ec) {
    if (!old.empty()) fs::rename(old, final_, ec);
    throw IoError(final_ + ": cannot move the new directory into place");
  }
  committed_ = true;
  unregisterStaging(slot_);
  slot_ = -1;
  if (!old.empty()) fs::remove_all(old, ec);
}

void StagingDir::commitInto(const std::vector<std::string>& owned) {
  std::error_code ec;
  if (!fs::exists(final_)) {
    commit();
    return;
  }
  if (!fs::is_directory(final_)) throw IoError(final_ + ": exists and is not a directory");
  for (const auto& name : owned)
    if (!fs::exists(fs::path(tmp_) / name)) {
      fs::remove_all(fs::path(final_) / name, ec);
      if (ec) throw IoError(final_ + "/" + name + ": cannot remove the previous output: " + ec.message());
    }
  for (const auto& e : fs::directory_iterator(tmp_)) {
    const fs::path to = fs::path(final_) / e.path().filename();
    if (fs::is_directory(to) && !fs::is_symlink(to)) fs::remove_all(to, ec);
    fs::rename(e.path(), to, ec);
    if (ec) throw IoError(to.string() + ": cannot move the new output into place: " + ec.message());
  }
  fs::remove_all(tmp_, ec);
  committed_ = true;
  unregisterStaging(slot_);
  slot_ = -1;
}

void refuseOutputOverInputs(const std::string& out, const std::vector<std::string>& inputs) {
  const fs::path o = resolved(out);
  for (const auto& in : inputs) {
    if (in.empty()) continue;
    const fs::path i = resolved(in);
    const char* how = o == i ? "is the input" : within(o, i) ? "lies inside the input" : within(i, o) ? "contains the input" : nullptr;
    if (how)
      throw IoError("the output " + out + " " + how + " " + in +
                    ": refusing to write there (it could overwrite or delete the input; nothing was written)");
  }
}

void writeFileAtomic(const std::string& path, const std::string& content, bool sync) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  auto fail = [&](int fd, const char* what) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    throw IoError(path + ": " + what + ": " + std::strerror(e));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(-1, "cannot create");
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail(fd, "write failed");
    done += static_cast<std::size_t>(w);
  }
  if (sync && ::fsync(fd) != 0) fail(fd, "fsync failed");
  if (::close(fd) != 0) fail(-1, "close failed");
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail(-1, "rename failed");
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace ess::io
