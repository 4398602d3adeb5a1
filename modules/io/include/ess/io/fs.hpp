#pragma once
// File-system helpers that keep failures from leaving half-written output behind.

#include <string>
#include <vector>

namespace ess::io {

/// A directory built under a temporary name beside `final_path` (`<final>.partial-<pid>`) and
/// renamed into place by commit(). Destroyed without commit (an exception, a failure) it is removed
/// with its content; so is it on SIGINT/SIGTERM once removeStagingOnSignals() was called. A
/// `<final>.partial-<pid>` whose process is gone (SIGKILL, power loss) is removed when the next
/// StagingDir for the same `final_path` is created.
class StagingDir {
 public:
  /// Throws ess::IoError when `final_path` exists and `overwrite` is false.
  StagingDir(std::string final_path, bool overwrite);
  ~StagingDir();
  StagingDir(const StagingDir&) = delete;
  StagingDir& operator=(const StagingDir&) = delete;

  /// The temporary directory to write into.
  const std::string& path() const { return tmp_; }
  /// A path inside the temporary directory.
  std::string file(const std::string& name) const { return tmp_ + "/" + name; }
  /// Moves the directory to its final name (replacing an old one when overwrite was allowed).
  void commit();
  /// Moves each entry of the temporary directory into the final directory (created when missing),
  /// replacing entries of the same name, after removing the entries of `owned` (the names this
  /// output may hold) that the new output lacks; other entries of the final directory are kept.
  /// Each move is a rename: nothing is copied, so a full disk cannot fail it half-way.
  void commitInto(const std::vector<std::string>& owned);

 private:
  std::string final_, tmp_;
  bool overwrite_, committed_ = false;
  int slot_ = -1;  ///< in the signal handler's table
};

/// Installs SIGINT, SIGTERM and SIGHUP handlers that remove every uncommitted StagingDir and then
/// let the process die of the signal as before. For the tools that write outputs (ess-world,
/// ess-plan, ess-offline); processes with their own stop handling do not call it.
void removeStagingOnSignals();

/// Call first in main(): where the kernel gives transparent huge pages only on request
/// (/sys/kernel/mm/transparent_hugepage/enabled is "madvise", Debian's default), re-executes the
/// program once, same pid and arguments, with glibc's malloc asked for them
/// (GLIBC_TUNABLES=glibc.malloc.hugetlb=1). The tools allocate scans and clouds of tens to
/// hundreds of MB, and first-touch page faults on 4 kB pages were up to half of ess-register's
/// time. Results do not change. ESS_HUGEPAGES=0 turns it off; a failed exec carries on as before.
void useHugePageMalloc(char** argv);

/// Throws ess::IoError (naming both) when the output path `out` is one of `inputs`, lies inside
/// one of them or contains one: writing (or --force replacing) there would overwrite or delete an
/// input. Paths are compared absolute and with symbolic links resolved. Nothing is touched.
void refuseOutputOverInputs(const std::string& out, const std::vector<std::string>& inputs);

/// Writes `content` to `path` atomically (temporary file, fsync, rename). Throws ess::IoError
/// naming `path` and the reason (e.g. "No space left on device"); the temporary is removed.
/// `sync` false: no fsync (a process that dies leaves the old or the new file whole; a power loss
/// may lose the newest): for state rewritten many times a second.
void writeFileAtomic(const std::string& path, const std::string& content, bool sync = true);
/// Reads a whole file; throws ess::IoError.
std::string readFile(const std::string& path);

}  // namespace ess::io
