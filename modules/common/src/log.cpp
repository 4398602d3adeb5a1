#include "ess/common/log.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iomanip>
#include <iostream>

namespace ess::log {
namespace {
Level initialLevel() {
  const char* e = std::getenv("ESS_LOG_LEVEL");
  if (!e) return Level::Info;
  if (!std::strcmp(e, "debug")) return Level::Debug;
  if (!std::strcmp(e, "warn")) return Level::Warn;
  if (!std::strcmp(e, "error")) return Level::Error;
  return Level::Info;
}
struct State {
  std::mutex mu;
  Level level = initialLevel();
  std::ofstream file;
};
State& state() {
  static State s;
  return s;
}
const char* name(Level l) {
  switch (l) {
    case Level::Debug: return "debug";
    case Level::Info: return "info";
    case Level::Warn: return "warn";
    default: return "error";
  }
}
}  // namespace

void setLevel(Level l) { state().level = l; }
Level level() { return state().level; }

void setFile(const std::string& path) {
  auto& s = state();
  std::lock_guard<std::mutex> lock(s.mu);
  if (s.file.is_open()) s.file.close();
  if (!path.empty()) s.file.open(path, std::ios::app);
}

std::string sanitize(const std::string& text, std::size_t max_bytes) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  out.reserve(std::min(text.size(), max_bytes));
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (i == max_bytes) return out + "...";
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

void write(Level l, const std::string& raw) {
  auto& s = state();
  if (l < s.level) return;
  const std::string message = sanitize(raw);
  std::lock_guard<std::mutex> lock(s.mu);
  std::cerr << "[" << name(l) << "] " << message << "\n";
  if (s.file.is_open()) {
    // Wall-clock stamps belong to the log line only, never to results.
    const auto now = std::chrono::system_clock::now();
    const std::time_t t = std::chrono::system_clock::to_time_t(now);
    std::tm tm{};
    gmtime_r(&t, &tm);
    s.file << std::put_time(&tm, "%Y-%m-%dT%H:%M:%SZ") << " [" << name(l) << "] " << message
           << "\n";
    s.file.flush();
  }
}

}  // namespace ess::log
