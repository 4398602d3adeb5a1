#pragma once
// File-system helpers that keep failures from leaving half-written output behind.

#include <string>

namespace ess::io {

/// A directory built under a temporary name beside `final_path` and renamed into place by
/// commit(). Destroyed without commit (an exception, a failure) it is removed with its content.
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

 private:
  std::string final_, tmp_;
  bool overwrite_, committed_ = false;
};

/// Writes `content` to `path` atomically (temporary file, fsync, rename).
void writeFileAtomic(const std::string& path, const std::string& content);
/// Reads a whole file; throws ess::IoError.
std::string readFile(const std::string& path);

}  // namespace ess::io
