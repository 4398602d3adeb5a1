#include "ess/io/scan_io.hpp"

#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"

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

// Decodes `n` records of `rec` bytes from `data` into the scan.
void decodeRecords(const std::string& path, const char* data, std::size_t n, std::size_t rec, const Field& fx,
                   const Field& fy, const Field& fz, const Field& fl, ScanData& scan) {
  scan.points_world.resize(n);
  scan.labels.resize(n);
  const bool fast = fx.type == Ty::F32 && fy.type == Ty::F32 && fz.type == Ty::F32 && fx.offset == 0 &&
                    fy.offset == 4 && fz.offset == 8 && fl.offset == 12 && fl.type == Ty::I32 && rec == 16;
  for (std::size_t i = 0; i < n; ++i) {
    const char* r = data + i * rec;
    Eigen::Vector3f p;
    std::int32_t label = -1;
    if (fast) {
      std::memcpy(p.data(), r, 12);
      std::memcpy(&label, r + 12, 4);
    } else {
      p = Eigen::Vector3f(static_cast<float>(decode(r + fx.offset, fx.type)),
                          static_cast<float>(decode(r + fy.offset, fy.type)),
                          static_cast<float>(decode(r + fz.offset, fz.type)));
      if (fl.offset >= 0) label = static_cast<std::int32_t>(decode(r + fl.offset, fl.type));
    }
    if (!p.allFinite()) throw ParseError(path, 0, "point " + std::to_string(i) + " is not finite");
    scan.points_world[i] = p;
    scan.labels[i] = label;
  }
}

std::size_t parseCount(const std::string& tok, const std::string& path, int line, const char* what) {
  if (tok.empty() || tok.find_first_not_of("0123456789") != std::string::npos || tok.size() > 15)
    throw ParseError(path, line, std::string("bad ") + what + " '" + tok + "'");
  return static_cast<std::size_t>(std::stoull(tok));
}

ScanData readPly(const std::string& path, const std::string& buf) {
  ScanData scan;
  Header h{buf};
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
  const std::size_t avail = buf.size() - h.pos;
  if (rec == 0 || count > avail / rec)
    throw ParseError(path, 0, "truncated: " + std::to_string(count) + " points need " + std::to_string(count * rec) +
                                  " bytes of data, the file has " + std::to_string(avail));
  decodeRecords(path, buf.data() + h.pos, count, rec, fx, fy, fz, fl, scan);
  return scan;
}

ScanData readPcd(const std::string& path, const std::string& buf) {
  ScanData scan;
  Header h{buf};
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
  const std::size_t count = static_cast<std::size_t>(points);
  const std::size_t avail = buf.size() - h.pos;
  if (count > avail / rec)
    throw ParseError(path, 0, "truncated: " + std::to_string(count) + " points need " + std::to_string(count * rec) +
                                  " bytes of data, the file has " + std::to_string(avail));
  decodeRecords(path, buf.data() + h.pos, count, rec, fx, fy, fz, fl, scan);
  return scan;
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
  const std::string buf = readFile(path);
  return ext == Ext::Ply ? readPly(path, buf) : readPcd(path, buf);
}

}  // namespace ess::io
