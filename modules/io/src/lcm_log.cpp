#include "ess/io/lcm_log.hpp"

#include "ess/common/error.hpp"

#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <unistd.h>

namespace ess::io {

struct LcmLogReader::Impl {
  std::string path;
  std::unique_ptr<lcm::LogFile> log;
  std::uint64_t size = 0, good_end = 0;  ///< file size; end of the last complete event
  std::optional<std::int64_t> last_ts;
  bool accept_cut_tail = false;
};

LcmLogReader::LcmLogReader(const std::string& path, bool accept_cut_tail) : impl_(std::make_unique<Impl>()) {
  impl_->accept_cut_tail = accept_cut_tail;
  namespace fs = std::filesystem;
  impl_->path = path;
  report_.file = path;
  if (!fs::is_regular_file(path)) throw IoError(path + ": no such LCM log file");
  impl_->size = fs::file_size(path);
  if (impl_->size == 0) throw IoError(path + ": empty file, not an LCM log");
  // An LCM log starts with the event sync word 0xEDA1DA01 (big-endian).
  {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw IoError(path + ": cannot open: " + std::strerror(errno));
    unsigned char m[4] = {0, 0, 0, 0};
    const std::size_t n = std::fread(m, 1, 4, f);
    std::fclose(f);
    if (n != 4 || m[0] != 0xED || m[1] != 0xA1 || m[2] != 0xDA || m[3] != 0x01)
      throw IoError(path + ": not an LCM log (no event sync word at the start)");
  }
  impl_->log = std::make_unique<lcm::LogFile>(path, "r");
  if (!impl_->log->good()) throw IoError(path + ": cannot open the LCM log");
}

LcmLogReader::~LcmLogReader() = default;

// Whether the bytes after the last complete event are an event the end of the file cut short:
// its 28-byte header (sync word, event number, timestamp, channel and data lengths) or the
// lengths it states reach past the end.
bool LcmLogReader::cutTail() const {
  const std::uint64_t left = impl_->size - impl_->good_end;
  std::FILE* f = std::fopen(impl_->path.c_str(), "rb");
  if (!f) return false;
  unsigned char h[28];
  const bool seek = std::fseek(f, static_cast<long>(impl_->good_end), SEEK_SET) == 0;
  const std::size_t n = seek ? std::fread(h, 1, sizeof h, f) : 0;
  std::fclose(f);
  if (!seek || n < 4 || h[0] != 0xED || h[1] != 0xA1 || h[2] != 0xDA || h[3] != 0x01) return false;  // not an event's start
  if (n < sizeof h) return left < sizeof h;
  auto be32 = [&](int at) { return (std::uint32_t{h[at]} << 24) | (std::uint32_t{h[at + 1]} << 16) | (std::uint32_t{h[at + 2]} << 8) | h[at + 3]; };
  return sizeof h + std::uint64_t{be32(20)} + be32(24) > left;
}

bool LcmLogReader::next(LcmLogEvent& ev) {
  const lcm::LogEvent* e = impl_->log->readNextEvent();
  if (!e) {
    if (impl_->good_end != impl_->size && impl_->accept_cut_tail && cutTail()) {
      report_.truncated_tail_bytes = impl_->size - impl_->good_end;
      return false;
    }
    if (impl_->good_end != impl_->size)
      throw IoError(impl_->path + ": truncated or corrupt after event " + std::to_string(report_.events) + " (byte " +
                    std::to_string(impl_->good_end) + " of " + std::to_string(impl_->size) + ")");
    return false;
  }
  const long pos = std::ftell(impl_->log->getFilePtr());
  impl_->good_end = pos < 0 ? impl_->good_end : static_cast<std::uint64_t>(pos);
  ev.event_number = e->eventnum;
  ev.timestamp_us = e->timestamp;
  ev.channel = e->channel;
  ev.data.assign(static_cast<const std::uint8_t*>(e->data), static_cast<const std::uint8_t*>(e->data) + e->datalen);
  ++report_.events;
  if (impl_->last_ts) {
    if (ev.timestamp_us == *impl_->last_ts) ++report_.timestamps_repeated;
    else if (ev.timestamp_us < *impl_->last_ts) ++report_.timestamps_back;
  }
  impl_->last_ts = ev.timestamp_us;
  return true;
}

std::vector<LcmLogEvent> readLcmLog(const std::string& path, LcmLogReport* report) {
  LcmLogReader r(path);
  std::vector<LcmLogEvent> out;
  LcmLogEvent ev;
  while (r.next(ev)) out.push_back(ev);
  if (report) *report = r.report();
  return out;
}

struct LcmLogWriter::Impl {
  std::unique_ptr<lcm::LogFile> log;
};

LcmLogWriter::LcmLogWriter(const std::string& path)
    : impl_(std::make_unique<Impl>()), path_(path), tmp_(path + ".tmp-" + std::to_string(::getpid())) {
  impl_->log = std::make_unique<lcm::LogFile>(tmp_, "w");
  if (!impl_->log->good()) throw IoError(path + ": cannot write the LCM log");
}

LcmLogWriter::~LcmLogWriter() {
  if (impl_->log) {
    impl_->log.reset();
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

void LcmLogWriter::write(std::int64_t timestamp_us, const std::string& channel, const void* data, std::size_t size) {
  lcm::LogEvent e;
  e.eventnum = events_;
  e.timestamp = timestamp_us;
  e.channel = channel;
  e.datalen = static_cast<int32_t>(size);
  e.data = const_cast<void*>(data);
  if (impl_->log->writeEvent(&e) != 0) throw IoError(path_ + ": cannot write an event (disk full?)");
  ++events_;
}

void LcmLogWriter::close() {
  if (!impl_->log) return;
  const bool ok = std::fflush(impl_->log->getFilePtr()) == 0;
  impl_->log.reset();
  std::error_code ec;
  if (!ok) {
    std::filesystem::remove(tmp_, ec);
    throw IoError(path_ + ": cannot write the LCM log (flush failed)");
  }
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw IoError(path_ + ": cannot rename the LCM log into place: " + ec.message());
}

}  // namespace ess::io
