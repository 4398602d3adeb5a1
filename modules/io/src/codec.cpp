#include "codec.hpp"

#include <sys/stat.h>

#include <cctype>

namespace ess::io::detail {

int tySize(Ty t) {
  switch (t) {
    case Ty::I8: case Ty::U8: return 1;
    case Ty::I16: case Ty::U16: return 2;
    case Ty::I32: case Ty::U32: case Ty::F32: return 4;
    case Ty::F64: return 8;
    default: return 0;
  }
}

Ty plyTy(const std::string& t) {
  if (t == "char" || t == "int8") return Ty::I8;
  if (t == "uchar" || t == "uint8") return Ty::U8;
  if (t == "short" || t == "int16") return Ty::I16;
  if (t == "ushort" || t == "uint16") return Ty::U16;
  if (t == "int" || t == "int32") return Ty::I32;
  if (t == "uint" || t == "uint32") return Ty::U32;
  if (t == "float" || t == "float32") return Ty::F32;
  if (t == "double" || t == "float64") return Ty::F64;
  return Ty::Bad;
}

Ty pcdTy(char type, int size) {
  if (type == 'F' && size == 4) return Ty::F32;
  if (type == 'F' && size == 8) return Ty::F64;
  if (type == 'I' && size == 1) return Ty::I8;
  if (type == 'U' && size == 1) return Ty::U8;
  if (type == 'I' && size == 2) return Ty::I16;
  if (type == 'U' && size == 2) return Ty::U16;
  if (type == 'I' && size == 4) return Ty::I32;
  if (type == 'U' && size == 4) return Ty::U32;
  return Ty::Bad;
}

std::size_t parseCount(const std::string& tok, const std::string& path, int line, const char* what) {
  if (tok.empty() || tok.find_first_not_of("0123456789") != std::string::npos || tok.size() > 15)
    throw ParseError(path, line, std::string("bad ") + what + " '" + tok + "'");
  return static_cast<std::size_t>(std::stoull(tok));
}

bool HeaderLines::next(std::string& line) {
  if (pos >= buf.size()) return false;
  const auto nl = buf.find('\n', pos);
  const std::size_t end = nl == std::string::npos ? buf.size() : nl;
  line.assign(buf, pos, end - pos);
  pos = nl == std::string::npos ? buf.size() : nl + 1;
  ++line_no;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

DataFile::DataFile(const std::string& path) : path_(path), f_(std::fopen(path.c_str(), "rb")) {
  if (!f_) throw IoError(path + ": cannot open");
  struct stat st {};
  if (::fstat(fileno(f_), &st) == 0 && S_ISREG(st.st_mode)) {
    size_ = static_cast<std::size_t>(st.st_size);
  } else {  // a pipe or a device: read it all, its size is what it gives
    while (more(std::size_t(1) << 20)) {
    }
    size_ = head_.size();
  }
}

DataFile::~DataFile() { std::fclose(f_); }

void DataFile::readHeader(const char* last, bool hash_comments) {
  std::size_t scanned = 0;  // start of the first line not yet looked at
  for (std::size_t chunk = 64 * 1024;; chunk *= 2) {
    for (;;) {
      const auto nl = head_.find('\n', scanned);
      const bool at_end = nl == std::string::npos;
      if (at_end && head_.size() < size_) break;  // incomplete line: read more
      const std::size_t end = at_end ? head_.size() : nl;
      if (scanned >= end && at_end) return;  // the whole file is in
      if (!(hash_comments && head_[scanned] == '#')) {
        std::size_t a = scanned;
        while (a < end && std::isspace(static_cast<unsigned char>(head_[a]))) ++a;
        std::size_t b = a;
        while (b < end && !std::isspace(static_cast<unsigned char>(head_[b]))) ++b;
        if (head_.compare(a, b - a, last) == 0) return;
      }
      if (at_end) return;
      scanned = nl + 1;
    }
    if (!more(chunk)) return;
  }
}

bool DataFile::take(char* dst, std::size_t n) {
  const std::size_t from_head = std::min(n, head_.size() - data_pos_);
  std::memcpy(dst, head_.data() + data_pos_, from_head);
  data_pos_ += from_head;
  const std::size_t rest = n - from_head;
  return rest == 0 || std::fread(dst + from_head, 1, rest, f_) == rest;
}

std::string DataFile::rest() {
  std::string out = head_.substr(data_pos_);
  data_pos_ = head_.size();
  char b[1 << 16];
  std::size_t got;
  while ((got = std::fread(b, 1, sizeof b, f_)) > 0) out.append(b, got);
  if (std::ferror(f_)) throw IoError(path_ + ": read error");
  return out;
}

bool DataFile::more(std::size_t n) {
  const std::size_t old = head_.size();
  head_.resize(old + n);
  const std::size_t got = std::fread(&head_[old], 1, n, f_);
  head_.resize(old + got);
  if (std::ferror(f_)) throw IoError(path_ + ": read error");
  return got > 0;
}

void appendXyzLabelRecords(std::string& out, const std::vector<Eigen::Vector3f>& points,
                           const std::vector<std::int32_t>& labels) {
  const std::size_t n = points.size(), at = out.size();
  out.resize(at + 16 * n);
  char* o = out.data() + at;
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(o + 16 * i, points[i].data(), 12);
    std::memcpy(o + 16 * i + 12, &labels[i], 4);
  }
}

void writeWhole(const std::string& path, const std::string& content) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw IoError(path + ": cannot write");
  const bool ok = content.empty() || std::fwrite(content.data(), 1, content.size(), f) == content.size();
  if (std::fclose(f) != 0 || !ok) throw IoError(path + ": write failed");
}

}  // namespace ess::io::detail
