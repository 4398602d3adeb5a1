#pragma once
// One small logger with levels: stderr and, optionally, a log file in the run directory.
// Libraries never print; they return values or throw. Apps and bridges log.

#include <fstream>
#include <mutex>
#include <sstream>
#include <string>

namespace ess::log {

enum class Level { Debug = 0, Info = 1, Warn = 2, Error = 3 };

/// Messages below this level are dropped (default Info; ESS_LOG_LEVEL=debug|info|warn|error).
void setLevel(Level level);
Level level();
/// Also append every message to `path` (created if missing). Empty path: stop.
void setFile(const std::string& path);
/// Writes one line; control bytes of `message` (C0, DEL: NUL, ESC, CR, LF, ...) are written as
/// \xNN (sanitize()), so that text taken from a message cannot forge or garble a log line.
void write(Level level, const std::string& message);

/// `text` with every control byte (below 0x20, and 0x7f) as \xNN and, beyond `max_bytes` of
/// input, cut with "...": text from a message made safe to log or to echo in a reply.
std::string sanitize(const std::string& text, std::size_t max_bytes = std::string::npos);

template <typename... Args>
std::string cat(Args&&... args) {
  std::ostringstream s;
  (s << ... << args);
  return s.str();
}
template <typename... Args>
void debug(Args&&... a) { if (level() <= Level::Debug) write(Level::Debug, cat(a...)); }
template <typename... Args>
void info(Args&&... a) { if (level() <= Level::Info) write(Level::Info, cat(a...)); }
template <typename... Args>
void warn(Args&&... a) { write(Level::Warn, cat(a...)); }
template <typename... Args>
void error(Args&&... a) { write(Level::Error, cat(a...)); }

}  // namespace ess::log
