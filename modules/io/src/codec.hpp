#pragma once
// What the PLY and PCD codecs share (private to ess::io): scalar types, a file read as a header
// plus a data stream, and the decoder of fixed-size x y z [label] records (the scans' hot path).

#include "ess/common/error.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace ess::io::detail {

// Scalar types of PLY properties and PCD fields.
enum class Ty { I8, U8, I16, U16, I32, U32, F32, F64, Bad };

int tySize(Ty t);
/// PLY type names (char/int8 ... double/float64); Ty::Bad when unknown.
Ty plyTy(const std::string& t);
/// PCD TYPE letter and SIZE; Ty::Bad when unsupported.
Ty pcdTy(char type, int size);

inline double decode(const char* p, Ty t) {
  switch (t) {
    case Ty::I8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
    case Ty::U8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case Ty::I16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case Ty::U16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case Ty::I32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case Ty::U32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case Ty::F32: { float v; std::memcpy(&v, p, 4); return v; }
    case Ty::F64: { double v; std::memcpy(&v, p, 8); return v; }
    default: return 0.0;
  }
}

/// A non-negative decimal count (at most 15 digits); ParseError "bad <what> '<tok>'" otherwise.
std::size_t parseCount(const std::string& tok, const std::string& path, int line, const char* what);

/// A value read as a double (ASCII, or a typed field of any type) as a 32-bit integer: false when
/// it is not a whole number in range (NaN, 1e45, 2.5), whose cast would be undefined or lossy.
inline bool wholeInt32(double v, std::int32_t& out) {
  if (!(v >= -2147483648.0 && v <= 2147483647.0) || v != static_cast<double>(static_cast<std::int64_t>(v))) return false;
  out = static_cast<std::int32_t>(v);
  return true;
}

/// Line by line over a header held in memory (CR before LF dropped); `pos` is where the next line starts.
struct HeaderLines {
  const std::string& buf;
  std::size_t pos = 0;
  int line_no = 0;
  bool next(std::string& line);
};

/// An open PLY or PCD file: the header (and whatever data followed it in the same reads) in
/// head(), the rest still in the file. One buffered read for the header, then large reads
/// straight into the caller's buffer: no per-value stream calls, and the file is never held whole.
class DataFile {
 public:
  explicit DataFile(const std::string& path);
  ~DataFile();
  DataFile(const DataFile&) = delete;
  DataFile& operator=(const DataFile&) = delete;

  const std::string& path() const { return path_; }
  /// Reads until head() holds a complete header line whose first word is `last` (PLY:
  /// end_header, PCD: DATA; lines starting with '#' are PCD comments when `hash_comments`), or
  /// the whole file.
  void readHeader(const char* last, bool hash_comments);
  const std::string& head() const { return head_; }
  /// Bytes of the file from `offset` on.
  std::size_t availableFrom(std::size_t offset) const { return size_ > offset ? size_ - offset : 0; }
  /// Positions the data stream at `offset` (within head()).
  void startData(std::size_t offset) { data_pos_ = std::min(offset, head_.size()); }
  /// The next `n` data bytes into `dst`; false when the file ends first.
  bool take(char* dst, std::size_t n);
  /// Everything from the data position to the end of the file.
  std::string rest();

 private:
  bool more(std::size_t n);

  std::string path_;
  std::FILE* f_;
  std::string head_;
  std::size_t size_ = 0, data_pos_ = 0;
};

/// A field of a binary record: byte offset and type (-1 offset: absent).
struct Field {
  long offset = -1;
  Ty type = Ty::Bad;
};

/// Where a file's point records are and what they hold.
struct RecordLayout {
  std::size_t data_offset = 0, count = 0, rec = 0;
  Field fx, fy, fz, fl;
};

/// Decodes the `count` records of `rec` bytes at data_offset, chunk by chunk (about 1 MB), and
/// gives each point (with its label when `with_labels` and the layout has one, else -1) to
/// `sink(i, p, label)`. Truncated data and non-finite points are ParseErrors naming the file.
template <class Sink>
void decodeRecords(DataFile& file, const RecordLayout& l, bool with_labels, Sink&& sink) {
  const std::string& path = file.path();
  const std::size_t avail = file.availableFrom(l.data_offset);
  if (l.rec == 0 || l.count > avail / l.rec)
    throw ParseError(path, 0, "truncated: " + std::to_string(l.count) + " points need " +
                                  std::to_string(l.count * l.rec) + " bytes of data, the file has " + std::to_string(avail));
  const Field &fx = l.fx, &fy = l.fy, &fz = l.fz, &fl = l.fl;
  const std::size_t rec = l.rec;
  const bool fast = fx.type == Ty::F32 && fy.type == Ty::F32 && fz.type == Ty::F32 && fx.offset == 0 &&
                    fy.offset == 4 && fz.offset == 8 && (!with_labels || (fl.offset == 12 && fl.type == Ty::I32));
  const bool labels = with_labels && fl.offset >= 0;
  file.startData(l.data_offset);
  const std::size_t per_chunk = std::max<std::size_t>(1, (std::size_t(1) << 20) / rec);
  std::vector<char> buf(std::min(l.count, per_chunk) * rec);
  for (std::size_t first = 0; first < l.count; first += per_chunk) {
    const std::size_t k = std::min(per_chunk, l.count - first);
    if (!file.take(buf.data(), k * rec))
      throw ParseError(path, 0, "truncated: the data ended after fewer than " + std::to_string(first + k) + " of " +
                                    std::to_string(l.count) + " points (the file shrank while read)");
    const char* r = buf.data();
    for (std::size_t i = 0; i < k; ++i, r += rec) {
      Eigen::Vector3f p;
      std::int32_t label = -1;
      if (fast) {
        std::memcpy(p.data(), r, 12);
        if (labels) std::memcpy(&label, r + 12, 4);
      } else {
        p = Eigen::Vector3f(static_cast<float>(decode(r + fx.offset, fx.type)),
                            static_cast<float>(decode(r + fy.offset, fy.type)),
                            static_cast<float>(decode(r + fz.offset, fz.type)));
        if (labels && !wholeInt32(decode(r + fl.offset, fl.type), label))  // a float label of 6e17 (found by fuzzing)
          throw ParseError(path, 0, "the label of point " + std::to_string(first + i) + " is not a 32-bit integer");
      }
      if (!p.allFinite()) throw ParseError(path, 0, "point " + std::to_string(first + i) + " is not finite");
      sink(first + i, p, label);
    }
  }
}

/// The 16-byte records float x y z, int32 label that every writer of the module emits.
void appendXyzLabelRecords(std::string& out, const std::vector<Eigen::Vector3f>& points,
                           const std::vector<std::int32_t>& labels);

/// Writes `content` to `path` (plain fopen/fwrite; IoError on failure).
void writeWhole(const std::string& path, const std::string& content);

}  // namespace ess::io::detail
