#pragma once
// Shared by the fuzz targets (tests/fuzz/targets, docs/fuzzing.md): the input as a file for the
// readers that take a path, and the rule every target checks: a reader given any bytes returns or
// throws one of its documented errors (ess::ParseError, ess::IoError). A crash, a sanitizer
// report, a hang or any other exception escaping it is a bug.

#include "ess/common/error.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

namespace ess::fuzz {

/// The directory for the input files: a per-process one in /dev/shm (RAM) when it exists, else
/// in $TMPDIR or /tmp; removed with its files at exit.
inline const std::string& scratchDir() {
  static const std::string dir = [] {
    std::string base = "/dev/shm";
    struct stat st {};
    if (stat(base.c_str(), &st) != 0 || !S_ISDIR(st.st_mode) || access(base.c_str(), W_OK) != 0) {
      const char* t = std::getenv("TMPDIR");
      base = t != nullptr && *t != '\0' ? t : "/tmp";
    }
    std::string d = base + "/ess-fuzz-" + std::to_string(getpid());
    mkdir(d.c_str(), 0700);
    static std::string to_remove = d;
    std::atexit([] {
      // The few names inputFile() writes; the directory itself last.
      for (const char* n : {"in.obj", "in.ply", "in.pcd", "in.truth", "in.ini", "in.tsv", "in.csv", "in.bin"})
        std::remove((to_remove + "/" + n).c_str());
      rmdir(to_remove.c_str());
    });
    return d;
  }();
  return dir;
}

/// Writes the input to scratchDir()/`name` (e.g. "in.obj": the readers dispatch on the
/// extension) and returns its path.
inline std::string inputFile(const std::uint8_t* data, std::size_t size, const char* name) {
  const std::string path = scratchDir() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) { std::perror(path.c_str()); std::abort(); }
  if (size > 0 && std::fwrite(data, 1, size, f) != size) { std::perror(path.c_str()); std::abort(); }
  std::fclose(f);
  return path;
}

/// A broken property of a reader (not an input error): printed, then abort() so that libFuzzer
/// saves the input.
[[noreturn]] inline void bug(const std::string& what) {
  std::fprintf(stderr, "BUG: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

/// Runs `read`; returns true when it returned, false when it threw a documented error, and
/// calls bug() for any other exception.
template <class F>
bool readsOrRejects(const char* reader, F&& read) {
  try {
    read();
    return true;
  } catch (const ess::ParseError&) {
    return false;
  } catch (const ess::IoError&) {
    return false;
  } catch (const std::exception& e) {
    bug(std::string(reader) + " threw an undocumented exception: " + e.what());
  }
}

}  // namespace ess::fuzz
