#include "ess/io/fs.hpp"

#include "ess/common/error.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::io {

StagingDir::StagingDir(std::string final_path, bool overwrite)
    : final_(std::move(final_path)), overwrite_(overwrite) {
  while (final_.size() > 1 && final_.back() == '/') final_.pop_back();
  if (fs::exists(final_) && !overwrite_)
    throw IoError(final_ + ": already exists (use --force to replace it)");
  const fs::path parent = fs::path(final_).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  tmp_ = final_ + ".partial-" + std::to_string(::getpid());
  fs::remove_all(tmp_, ec);
  if (!fs::create_directories(tmp_, ec) || ec) throw IoError(tmp_ + ": cannot create directory: " + ec.message());
}

StagingDir::~StagingDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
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
  if (!old.empty()) fs::remove_all(old, ec);
}

void writeFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw IoError(tmp + ": cannot write");
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w <= 0) { ::close(fd); ::unlink(tmp.c_str()); throw IoError(tmp + ": write failed"); }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) { ::unlink(tmp.c_str()); throw IoError(tmp + ": fsync failed"); }
  if (::rename(tmp.c_str(), path.c_str()) != 0) { ::unlink(tmp.c_str()); throw IoError(path + ": rename failed"); }
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace ess::io
