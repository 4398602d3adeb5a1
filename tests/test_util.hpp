#pragma once
// A temporary directory removed at the end of a test.

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <fstream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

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

}  // namespace ess::test
