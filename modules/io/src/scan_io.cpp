#include "ess/io/scan_io.hpp"

#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace ess::io {
namespace {

enum class Ext { Ply, Pcd };

Ext extensionOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash) ? "" : path.substr(dot + 1);
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "ply") return Ext::Ply;
  if (ext == "pcd") return Ext::Pcd;
  throw IoError(path + ": unknown scan format (expected .ply or .pcd)");
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

bool isWord(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (std::isspace(static_cast<unsigned char>(c)) || !std::isprint(static_cast<unsigned char>(c))) return false;
  return true;
}

// Scalar types of PLY properties and PCD fields.
enum class Ty { I8, U8, I16, U16, I32, U32, F32, F64, Bad };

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

double decode(const char* p, Ty t) {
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

// A field of a binary record: byte offset and type (-1 offset: absent).
struct Field {
  long offset = -1;
  Ty type = Ty::Bad;
};

// Line-by-line reader over the file's header.
struct Header {
  const std::string& buf;
  std::size_t pos = 0;
  int line_no = 0;
  bool next(std::string& line) {
    if (pos >= buf.size()) return false;
    const auto nl = buf.find('\n', pos);
    const std::size_t end = nl == std::string::npos ? buf.size() : nl;
    line.assign(buf, pos, end - pos);
    pos = nl == std::string::npos ? buf.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  }
};

// "KEY VALUE" after a "meta" keyword.
void parseMeta(const std::string& rest, ScanData& scan) {
  std::size_t a = rest.find_first_not_of(' ');
  if (a == std::string::npos) return;
  const std::size_t b = rest.find(' ', a);
  const std::string key = rest.substr(a, b == std::string::npos ? std::string::npos : b - a);
  const std::string value = b == std::string::npos ? "" : rest.substr(b + 1);
  scan.meta[key] = value;
}

Eigen::Isometry3d poseFrom(const double t[3], double qw, double qx, double qy, double qz, const std::string& path,
                           int line) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(t[i])) throw ParseError(path, line, "sensor pose is not finite");
  Eigen::Quaterniond q(qw, qx, qy, qz);
  const double n = q.norm();
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-3)
    throw ParseError(path, line, "sensor pose quaternion is not unit (norm " + num(n) + ")");
  q.normalize();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = q.toRotationMatrix();
  p.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  return p;
}

// An open scan file: the header (and whatever data followed it in the same reads) in `head`, the
// rest still in the file. One buffered read for the header, then large reads straight into the
// decoder's chunk buffer: no per-point stream calls, and the file is never held whole.
class ScanFile {
 public:
  explicit ScanFile(const std::string& path) : path_(path), f_(std::fopen(path.c_str(), "rb")) {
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
  ~ScanFile() { std::fclose(f_); }
  ScanFile(const ScanFile&) = delete;
  ScanFile& operator=(const ScanFile&) = delete;

  /// Reads until `head` holds a complete header line whose first word is `last` (PLY: end_header,
  /// PCD: DATA; lines starting with '#' are PCD comments when `hash_comments`), or the whole file.
  void readHeader(const char* last, bool hash_comments) {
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
  const std::string& head() const { return head_; }
  /// Bytes of the file from `offset` on.
  std::size_t availableFrom(std::size_t offset) const { return size_ > offset ? size_ - offset : 0; }
  /// Positions the data stream at `offset` (within `head`).
  void startData(std::size_t offset) { data_pos_ = std::min(offset, head_.size()); }
  /// The next `n` data bytes into `dst`; false when the file ends first.
  bool take(char* dst, std::size_t n) {
    const std::size_t from_head = std::min(n, head_.size() - data_pos_);
    std::memcpy(dst, head_.data() + data_pos_, from_head);
    data_pos_ += from_head;
    const std::size_t rest = n - from_head;
    return rest == 0 || std::fread(dst + from_head, 1, rest, f_) == rest;
  }

 private:
  bool more(std::size_t n) {
    const std::size_t old = head_.size();
    head_.resize(old + n);
    const std::size_t got = std::fread(&head_[old], 1, n, f_);
    head_.resize(old + got);
    if (std::ferror(f_)) throw IoError(path_ + ": read error");
    return got > 0;
  }

  std::string path_;
  std::FILE* f_;
  std::string head_;
  std::size_t size_ = 0, data_pos_ = 0;
};

// Where a scan's vertex records are and what they hold (the header's findings).
struct Layout {
  std::size_t data_offset = 0, count = 0, rec = 0;
  Field fx, fy, fz, fl;
};

// Decodes the `count` records of `rec` bytes at data_offset, chunk by chunk, and gives each point
// (with its label when `with_labels`, else -1) to `sink(i, p, label)`. Non-finite points throw.
template <class Sink>
void decodeRecords(const std::string& path, ScanFile& file, const Layout& l, bool with_labels, Sink&& sink) {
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
        if (labels) label = static_cast<std::int32_t>(decode(r + fl.offset, fl.type));
      }
      if (!p.allFinite()) throw ParseError(path, 0, "point " + std::to_string(first + i) + " is not finite");
      sink(first + i, p, label);
    }
  }
}

std::size_t parseCount(const std::string& tok, const std::string& path, int line, const char* what) {
  if (tok.empty() || tok.find_first_not_of("0123456789") != std::string::npos || tok.size() > 15)
    throw ParseError(path, line, std::string("bad ") + what + " '" + tok + "'");
  return static_cast<std::size_t>(std::stoull(tok));
}

// Parses a PLY header (pose and meta into `scan`); the records are left to decodeRecords.
Layout readPlyHeader(const std::string& path, ScanFile& file, ScanData& scan) {
  file.readHeader("end_header", false);
  Header h{file.head()};
  std::string line;
  if (!h.next(line) || line != "ply") throw ParseError(path, 1, "not a PLY file (no 'ply' magic)");
  bool have_pose = false, have_format = false, in_vertex = false, vertex_seen = false, ended = false;
  long long comment_points = -1;
  std::size_t count = 0, rec = 0;
  Field fx, fy, fz, fl;
  while (h.next(line)) {
    std::istringstream s(line);
    std::string kw;
    s >> kw;
    if (kw == "format") {
      std::string f;
      s >> f;
      if (f != "binary_little_endian")
        throw ParseError(path, h.line_no, "scan PLY must be binary_little_endian (found '" + f + "')");
      have_format = true;
    } else if (kw == "comment") {
      std::string what;
      s >> what;
      if (what == "sensor_pose") {
        double v[7];
        for (double& x : v)
          if (!(s >> x)) throw ParseError(path, h.line_no, "sensor_pose needs x y z qx qy qz qw");
        scan.sensor_pose_world = poseFrom(v, v[6], v[3], v[4], v[5], path, h.line_no);
        have_pose = true;
      } else if (what == "points") {
        std::string tok;
        s >> tok;
        comment_points = static_cast<long long>(parseCount(tok, path, h.line_no, "point count"));
      } else if (what == "meta") {
        std::string rest;
        std::getline(s, rest);
        parseMeta(rest, scan);
      }
    } else if (kw == "obj_info" || kw.empty()) {
      continue;
    } else if (kw == "element") {
      std::string name, tok;
      s >> name >> tok;
      const std::size_t c = parseCount(tok, path, h.line_no, "element count");
      if (!vertex_seen) {
        if (name != "vertex") throw ParseError(path, h.line_no, "the first PLY element must be 'vertex'");
        vertex_seen = in_vertex = true;
        count = c;
      } else {
        in_vertex = false;  // later elements (faces, ...) are ignored
      }
    } else if (kw == "property") {
      if (!vertex_seen) throw ParseError(path, h.line_no, "property before any element");
      if (!in_vertex) continue;
      std::string type, name;
      s >> type >> name;
      if (type == "list") throw ParseError(path, h.line_no, "list properties in 'vertex' are not supported");
      const Ty t = plyTy(type);
      if (t == Ty::Bad) throw ParseError(path, h.line_no, "unknown PLY type '" + type + "'");
      const Field f{static_cast<long>(rec), t};
      if (name == "x") fx = f;
      else if (name == "y") fy = f;
      else if (name == "z") fz = f;
      else if (name == "object_id" || (name == "label" && fl.offset < 0)) fl = f;
      rec += static_cast<std::size_t>(tySize(t));
    } else if (kw == "end_header") {
      ended = true;
      break;
    } else {
      throw ParseError(path, h.line_no, "unexpected PLY header keyword '" + kw + "'");
    }
  }
  if (!ended) throw ParseError(path, h.line_no, "PLY header has no end_header");
  if (!have_format) throw ParseError(path, h.line_no, "PLY header has no format line");
  if (!vertex_seen) throw ParseError(path, h.line_no, "PLY has no vertex element");
  if (fx.offset < 0 || fy.offset < 0 || fz.offset < 0) throw ParseError(path, h.line_no, "PLY vertex lacks x, y or z");
  for (const Field* f : {&fx, &fy, &fz})
    if (f->type != Ty::F32 && f->type != Ty::F64) throw ParseError(path, h.line_no, "PLY x y z must be float or double");
  if (!have_pose) throw ParseError(path, h.line_no, "PLY has no 'comment sensor_pose x y z qx qy qz qw'");
  if (comment_points >= 0 && static_cast<std::size_t>(comment_points) != count)
    throw ParseError(path, h.line_no, "'comment points " + std::to_string(comment_points) +
                                          "' disagrees with 'element vertex " + std::to_string(count) + "'");
  return Layout{h.pos, count, rec, fx, fy, fz, fl};
}

// Parses a PCD header (pose and meta into `scan`); the records are left to decodeRecords.
Layout readPcdHeader(const std::string& path, ScanFile& file, ScanData& scan) {
  file.readHeader("DATA", true);
  Header h{file.head()};
  std::string line;
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  long long width = -1, height = -1, points = -1;
  bool have_pose = false, have_data = false;
  while (h.next(line)) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      std::istringstream s(line.substr(1));
      std::string what;
      s >> what;
      if (what == "meta") {
        std::string rest;
        std::getline(s, rest);
        parseMeta(rest, scan);
      }
      continue;
    }
    std::istringstream s(line);
    std::string kw, tok;
    s >> kw;
    try {
      if (kw == "VERSION") continue;
      if (kw == "FIELDS") { while (s >> tok) fields.push_back(tok); }
      else if (kw == "SIZE") { while (s >> tok) sizes.push_back(static_cast<int>(parseCount(tok, path, h.line_no, "SIZE"))); }
      else if (kw == "TYPE") { while (s >> tok) types.push_back(tok.size() == 1 ? tok[0] : '?'); }
      else if (kw == "COUNT") { while (s >> tok) counts.push_back(static_cast<int>(parseCount(tok, path, h.line_no, "COUNT"))); }
      else if (kw == "WIDTH") { s >> tok; width = static_cast<long long>(parseCount(tok, path, h.line_no, "WIDTH")); }
      else if (kw == "HEIGHT") { s >> tok; height = static_cast<long long>(parseCount(tok, path, h.line_no, "HEIGHT")); }
      else if (kw == "POINTS") { s >> tok; points = static_cast<long long>(parseCount(tok, path, h.line_no, "POINTS")); }
      else if (kw == "VIEWPOINT") {
        double v[7];
        for (double& x : v)
          if (!(s >> x)) throw ParseError(path, h.line_no, "VIEWPOINT needs tx ty tz qw qx qy qz");
        scan.sensor_pose_world = poseFrom(v, v[3], v[4], v[5], v[6], path, h.line_no);
        have_pose = true;
      } else if (kw == "DATA") {
        s >> tok;
        if (tok != "binary") throw ParseError(path, h.line_no, "scan PCD must be DATA binary (found '" + tok + "')");
        have_data = true;
        break;
      } else {
        throw ParseError(path, h.line_no, "unexpected PCD header line '" + kw + "'");
      }
    } catch (const std::out_of_range&) {
      throw ParseError(path, h.line_no, "number out of range");
    }
  }
  if (!have_data) throw ParseError(path, h.line_no, "PCD header has no DATA line");
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (fields.empty() || fields.size() != sizes.size() || fields.size() != types.size() || fields.size() != counts.size())
    throw ParseError(path, h.line_no, "PCD header lacks consistent FIELDS/SIZE/TYPE/COUNT");
  if (points < 0) throw ParseError(path, h.line_no, "PCD header has no POINTS");
  if (width >= 0 && height >= 0 && width * height != points)
    throw ParseError(path, h.line_no, "PCD WIDTH x HEIGHT disagrees with POINTS");
  if (!have_pose) throw ParseError(path, h.line_no, "PCD has no VIEWPOINT (the sensor pose)");
  Field fx, fy, fz, fl;
  std::size_t rec = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const Ty t = pcdTy(types[i], sizes[i]);
    if (t == Ty::Bad || counts[i] < 1) throw ParseError(path, h.line_no, "unsupported PCD field '" + fields[i] + "'");
    const Field f{static_cast<long>(rec), t};
    const bool scalar = counts[i] == 1;
    if (fields[i] == "x" && scalar) fx = f;
    else if (fields[i] == "y" && scalar) fy = f;
    else if (fields[i] == "z" && scalar) fz = f;
    else if ((fields[i] == "label" || fields[i] == "object_id") && scalar && fl.offset < 0) fl = f;
    rec += static_cast<std::size_t>(sizes[i]) * static_cast<std::size_t>(counts[i]);
  }
  if (fx.offset < 0 || fy.offset < 0 || fz.offset < 0) throw ParseError(path, h.line_no, "PCD has no x y z fields");
  for (const Field* f : {&fx, &fy, &fz})
    if (f->type != Ty::F32 && f->type != Ty::F64) throw ParseError(path, h.line_no, "PCD x y z must be F 4 or F 8");
  return Layout{h.pos, static_cast<std::size_t>(points), rec, fx, fy, fz, fl};
}

Layout readHeader(const std::string& path, Ext ext, ScanFile& file, ScanData& scan) {
  return ext == Ext::Ply ? readPlyHeader(path, file, scan) : readPcdHeader(path, file, scan);
}

}  // namespace

void writeScan(const std::string& path, const std::vector<Eigen::Vector3f>& points_world,
               const std::vector<std::int32_t>& labels, const Eigen::Isometry3d& sensor_pose_world,
               const std::map<std::string, std::string>& meta) {
  const Ext ext = extensionOf(path);
  if (points_world.size() != labels.size())
    throw std::invalid_argument("writeScan: " + std::to_string(points_world.size()) + " points but " +
                                std::to_string(labels.size()) + " labels");
  for (std::size_t i = 0; i < points_world.size(); ++i)
    if (!points_world[i].allFinite()) throw std::invalid_argument("writeScan: point " + std::to_string(i) + " is not finite");
  const Eigen::Matrix3d R = sensor_pose_world.linear();
  const Eigen::Vector3d t = sensor_pose_world.translation();
  if (!R.allFinite() || !t.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      R.determinant() < 0.0)
    throw std::invalid_argument("writeScan: the sensor pose is not a finite rigid transform");
  for (const auto& [k, v] : meta)
    if (!isWord(k) || v.find_first_of("\r\n") != std::string::npos)
      throw std::invalid_argument("writeScan: bad meta entry '" + k + "' (key a word, value one line)");
  Eigen::Quaterniond q(R);
  q.normalize();
  const std::size_t n = points_world.size();

  std::string head;
  if (ext == Ext::Ply) {
    head = "ply\nformat binary_little_endian 1.0\ncomment ess scan, world frame, metres\n";
    head += "comment sensor_pose " + num(t.x()) + " " + num(t.y()) + " " + num(t.z()) + " " + num(q.x()) + " " +
            num(q.y()) + " " + num(q.z()) + " " + num(q.w()) + "\n";
    head += "comment points " + std::to_string(n) + "\n";
    for (const auto& [k, v] : meta) head += "comment meta " + k + " " + v + "\n";
    head += "element vertex " + std::to_string(n) +
            "\nproperty float x\nproperty float y\nproperty float z\nproperty int object_id\nend_header\n";
  } else {
    head = "# .PCD v0.7 - Point Cloud Data file format\n# ess scan, world frame, metres; VIEWPOINT = sensor pose\n";
    for (const auto& [k, v] : meta) head += "# meta " + k + " " + v + "\n";
    head += "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\n";
    head += "WIDTH " + std::to_string(n) + "\nHEIGHT 1\n";
    head += "VIEWPOINT " + num(t.x()) + " " + num(t.y()) + " " + num(t.z()) + " " + num(q.w()) + " " + num(q.x()) +
            " " + num(q.y()) + " " + num(q.z()) + "\n";
    head += "POINTS " + std::to_string(n) + "\nDATA binary\n";
  }
  std::string content;
  content.reserve(head.size() + 16 * n);
  content = head;
  content.resize(head.size() + 16 * n);
  char* out = content.data() + head.size();
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(out + 16 * i, points_world[i].data(), 12);
    std::memcpy(out + 16 * i + 12, &labels[i], 4);
  }
  writeFileAtomic(path, content);
}

void writeScan(const std::string& path, const ScanData& scan) {
  writeScan(path, scan.points_world, scan.labels, scan.sensor_pose_world, scan.meta);
}

ScanData readScan(const std::string& path) {
  const Ext ext = extensionOf(path);
  ScanFile file(path);
  ScanData scan;
  const Layout l = readHeader(path, ext, file, scan);
  if (l.rec > 0 && l.count <= file.availableFrom(l.data_offset) / l.rec) {  // else decodeRecords throws
    scan.points_world.resize(l.count);
    scan.labels.resize(l.count);
  }
  Eigen::Vector3f* pts = scan.points_world.data();
  std::int32_t* labels = scan.labels.data();
  decodeRecords(path, file, l, true, [pts, labels](std::size_t i, const Eigen::Vector3f& p, std::int32_t label) {
    pts[i] = p;
    labels[i] = label;
  });
  return scan;
}

ScanPoints readScanPoints(const std::string& path, const std::function<bool(const Eigen::Vector3f&)>& keep) {
  const Ext ext = extensionOf(path);
  ScanFile file(path);
  ScanData header;
  const Layout l = readHeader(path, ext, file, header);
  ScanPoints out;
  out.sensor_pose_world = header.sensor_pose_world;
  out.points_in_file = l.count;
  const bool fits = l.rec > 0 && l.count <= file.availableFrom(l.data_offset) / l.rec;  // else decodeRecords throws
  if (!keep) {
    if (fits) out.points.resize(l.count);
    Eigen::Vector3f* pts = out.points.data();
    decodeRecords(path, file, l, false, [pts](std::size_t i, const Eigen::Vector3f& p, std::int32_t) { pts[i] = p; });
  } else {
    decodeRecords(path, file, l, false, [&](std::size_t, const Eigen::Vector3f& p, std::int32_t) {
      if (keep(p)) out.points.push_back(p);
    });
  }
  return out;
}

}  // namespace ess::io
