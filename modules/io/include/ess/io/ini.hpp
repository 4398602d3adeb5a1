#pragma once
// Typed reads from an MRPT INI file (params/*.ini) with errors that name the file, section and
// key; shared by the pipeline jobs and the processes.

#include "ess/common/error.hpp"

#include <mrpt/config/CConfigFile.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace ess::io {

class Ini {
 public:
  explicit Ini(const std::string& path) : path_(path), file_(checked(path)) {}
  const std::string& path() const { return path_; }
  bool has(const std::string& s, const std::string& k) const { return file_.keyExists(s, k); }
  bool hasSection(const std::string& s) const { return file_.sectionExists(s); }
  std::vector<std::string> sections() const {
    std::vector<std::string> v;
    file_.getAllSections(v);
    return v;
  }
  std::vector<std::string> keys(const std::string& s) const {
    std::vector<std::string> v;
    file_.getAllKeys(s, v);
    return v;
  }

  std::string string(const std::string& s, const std::string& k, const std::string& fallback) const {
    return has(s, k) ? file_.read_string(s, k, "", false) : fallback;
  }
  /// Space- or comma-separated words.
  std::vector<std::string> list(const std::string& s, const std::string& k) const {
    std::string v = string(s, k, "");
    for (auto& c : v)
      if (c == ',') c = ' ';
    std::vector<std::string> out;
    std::string w;
    for (std::size_t i = 0; i <= v.size(); ++i) {
      if (i == v.size() || v[i] == ' ' || v[i] == '\t') {
        if (!w.empty()) out.push_back(w);
        w.clear();
      } else {
        w += v[i];
      }
    }
    return out;
  }
  double number(const std::string& s, const std::string& k, double fallback) const {
    if (!has(s, k)) return fallback;
    const std::string v = file_.read_string(s, k, "", false);
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || end == v.c_str() || *end != '\0' || !std::isfinite(x)) fail(s, k, v, "a finite number");
    return x;
  }
  /// A non-empty space- or comma-separated list of finite numbers.
  std::vector<double> numbers(const std::string& s, const std::string& k, const std::vector<double>& fallback) const {
    if (!has(s, k)) return fallback;
    std::vector<double> out;
    for (const auto& w : list(s, k)) {
      char* end = nullptr;
      const double x = std::strtod(w.c_str(), &end);
      if (end == w.c_str() || *end != '\0' || !std::isfinite(x)) fail(s, k, raw(s, k), "a list of numbers");
      out.push_back(x);
    }
    if (out.empty()) fail(s, k, raw(s, k), "a non-empty list of numbers");
    return out;
  }
  /// The value as written ("" when the key is absent).
  std::string raw(const std::string& s, const std::string& k) const { return string(s, k, ""); }
  long long integer(const std::string& s, const std::string& k, long long fallback) const {
    const double x = number(s, k, static_cast<double>(fallback));
    if (x != std::floor(x)) fail(s, k, file_.read_string(s, k, "", false), "an integer");
    return static_cast<long long>(x);
  }
  /// A non-negative integer (seeds, counts).
  std::uint64_t count(const std::string& s, const std::string& k, std::uint64_t fallback) const {
    const long long v = integer(s, k, static_cast<long long>(fallback));
    if (v < 0) fail(s, k, std::to_string(v), "a non-negative integer");
    return static_cast<std::uint64_t>(v);
  }
  bool boolean(const std::string& s, const std::string& k, bool fallback) const {
    if (!has(s, k)) return fallback;
    const std::string v = file_.read_string(s, k, "", false);
    if (v == "true" || v == "1" || v == "yes") return true;
    if (v == "false" || v == "0" || v == "no") return false;
    fail(s, k, v, "true or false");
  }
  /// One of `choices`; returns its index.
  int choice(const std::string& s, const std::string& k, const std::vector<std::string>& choices, int fallback) const {
    if (!has(s, k)) return fallback;
    const std::string v = file_.read_string(s, k, "", false);
    for (std::size_t i = 0; i < choices.size(); ++i)
      if (choices[i] == v) return static_cast<int>(i);
    std::string all;
    for (const auto& c : choices) all += (all.empty() ? "" : ", ") + c;
    fail(s, k, v, "one of " + all);
  }
  [[noreturn]] void fail(const std::string& s, const std::string& k, const std::string& v, const std::string& want) const {
    throw ParseError(path_, 0, "[" + s + "] " + k + " = '" + v + "' is not " + want);
  }

 private:
  static const std::string& checked(const std::string& p) {
    if (!std::filesystem::is_regular_file(p)) throw IoError(p + ": parameter file not found");
    return p;
  }
  std::string path_;
  mrpt::config::CConfigFile file_;
};

}  // namespace ess::io
