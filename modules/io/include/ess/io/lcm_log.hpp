#pragma once
// LCM log files (lcm-logger's format, read and written with lcm::LogFile): the raw events in log
// order, with bad-input handling. A file that is missing or not an LCM log, or is truncated
// (an event cut short, bytes after the last complete event), is an ess::IoError naming the file
// and the event; log timestamps that go back or repeat are counted (the events are kept: their
// messages carry their own times, which the consumer checks).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ess::io {

struct LcmLogEvent {
  std::int64_t event_number = 0;
  std::int64_t timestamp_us = 0;   ///< when the logger received it
  std::string channel;
  std::vector<std::uint8_t> data;  ///< the encoded message
};

struct LcmLogReport {
  std::string file;
  long events = 0;
  long timestamps_back = 0, timestamps_repeated = 0;  ///< of the logger's timestamps
  /// Bytes of a last event cut short by the end of the file (a logger killed while it wrote: a
  /// power loss), when the reader was told to accept that; 0 otherwise.
  std::uint64_t truncated_tail_bytes = 0;
};

class LcmLogReader {
 public:
  /// Throws ess::IoError naming `path` when it cannot be opened or does not start as an LCM log.
  /// With `accept_cut_tail`, a last event that the end of the file cuts short (its header or its
  /// lengths reach past the end) ends the log cleanly (report().truncated_tail_bytes); corruption
  /// elsewhere is still an error.
  explicit LcmLogReader(const std::string& path, bool accept_cut_tail = false);
  ~LcmLogReader();
  LcmLogReader(const LcmLogReader&) = delete;
  LcmLogReader& operator=(const LcmLogReader&) = delete;
  /// The next event; false at the clean end of the file. Throws ess::IoError (file, event number,
  /// byte offset) on a truncated or corrupt event.
  bool next(LcmLogEvent& ev);
  const LcmLogReport& report() const { return report_; }

 private:
  bool cutTail() const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LcmLogReport report_;
};

/// Every event of the file (LcmLogReader until the end).
std::vector<LcmLogEvent> readLcmLog(const std::string& path, LcmLogReport* report = nullptr);

/// Writes events as an LCM log (atomically: a temporary beside `path`, renamed).
class LcmLogWriter {
 public:
  explicit LcmLogWriter(const std::string& path);
  /// Removes the temporary when close() was not called.
  ~LcmLogWriter();
  LcmLogWriter(const LcmLogWriter&) = delete;
  LcmLogWriter& operator=(const LcmLogWriter&) = delete;
  void write(std::int64_t timestamp_us, const std::string& channel, const void* data, std::size_t size);
  /// Flushes and renames into place.
  void close();
  long events() const { return events_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_, tmp_;
  long events_ = 0;
};

}  // namespace ess::io
