#include "ess/io/cloud_io.hpp"

#include "ess/common/error.hpp"
#include "ply.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace ess::io {
namespace {

void writeAll(std::FILE* f, const void* data, std::size_t bytes, const std::string& path) {
  if (bytes && std::fwrite(data, 1, bytes, f) != bytes) throw IoError(path + ": write failed");
}

// Interleaves x y z label as 16-byte records.
std::vector<char> records(const world::LabeledCloud& c) {
  std::vector<char> buf(16 * c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    std::memcpy(buf.data() + 16 * i, c.points[i].data(), 12);
    std::memcpy(buf.data() + 16 * i + 12, &c.labels[i], 4);
  }
  return buf;
}

world::LabeledCloud readPcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open");
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  std::size_t points = 0;
  std::string data, line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string kw, tok;
    s >> kw;
    if (kw == "FIELDS") { while (s >> tok) fields.push_back(tok); }
    else if (kw == "SIZE") { while (s >> tok) sizes.push_back(std::stoi(tok)); }
    else if (kw == "TYPE") { while (s >> tok) types.push_back(tok[0]); }
    else if (kw == "COUNT") { while (s >> tok) counts.push_back(std::stoi(tok)); }
    else if (kw == "POINTS") { long long n = -1; s >> n; if (n < 0) throw ParseError(path, line_no, "bad POINTS"); points = static_cast<std::size_t>(n); }
    else if (kw == "DATA") { s >> data; break; }
    else if (kw == "VERSION" || kw == "WIDTH" || kw == "HEIGHT" || kw == "VIEWPOINT") continue;
    else throw ParseError(path, line_no, "unexpected PCD header line '" + kw + "'");
  }
  if (fields.empty() || fields.size() != sizes.size() || fields.size() != types.size())
    throw ParseError(path, line_no, "PCD header lacks consistent FIELDS/SIZE/TYPE");
  if (counts.empty()) counts.assign(fields.size(), 1);
  int ix = -1, iy = -1, iz = -1, il = -1;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (fields[i] == "x") ix = static_cast<int>(i);
    if (fields[i] == "y") iy = static_cast<int>(i);
    if (fields[i] == "z") iz = static_cast<int>(i);
    if (fields[i] == "label" || fields[i] == "object_id") il = static_cast<int>(i);
  }
  if (ix < 0 || iy < 0 || iz < 0) throw ParseError(path, line_no, "PCD has no x y z fields");
  world::LabeledCloud c;
  c.points.reserve(points);
  c.labels.reserve(points);
  auto decode = [&](const char* p, std::size_t f) -> double {
    const char t = types[f];
    const int sz = sizes[f];
    if (t == 'F' && sz == 4) { float v; std::memcpy(&v, p, 4); return v; }
    if (t == 'F' && sz == 8) { double v; std::memcpy(&v, p, 8); return v; }
    if (t == 'I' && sz == 4) { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    if (t == 'U' && sz == 4) { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    if (t == 'I' && sz == 2) { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    if (t == 'U' && sz == 2) { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    if (sz == 1) return t == 'I' ? static_cast<double>(static_cast<std::int8_t>(*p)) : static_cast<unsigned char>(*p);
    throw ParseError(path, 0, "unsupported PCD field type");
  };
  if (data == "ascii") {
    for (std::size_t i = 0; i < points; ++i) {
      if (!std::getline(in, line)) throw ParseError(path, line_no, "PCD has fewer points than POINTS");
      ++line_no;
      std::istringstream s(line);
      std::vector<double> vals;
      double v;
      while (s >> v) vals.push_back(v);
      if (vals.size() < fields.size()) throw ParseError(path, line_no, "PCD point has too few values");
      const Eigen::Vector3f p(static_cast<float>(vals[ix]), static_cast<float>(vals[iy]), static_cast<float>(vals[iz]));
      c.points.push_back(p);
      c.labels.push_back(il >= 0 ? static_cast<std::int32_t>(vals[il]) : -1);
    }
  } else if (data == "binary") {
    std::vector<std::size_t> offs(fields.size());
    std::size_t rec = 0;
    for (std::size_t i = 0; i < fields.size(); ++i) { offs[i] = rec; rec += static_cast<std::size_t>(sizes[i] * counts[i]); }
    std::vector<char> buf(rec * points);
    if (!in.read(buf.data(), static_cast<std::streamsize>(buf.size())))
      throw ParseError(path, 0, "binary PCD is shorter than its POINTS x record size");
    for (std::size_t i = 0; i < points; ++i) {
      const char* r = buf.data() + i * rec;
      c.points.emplace_back(static_cast<float>(decode(r + offs[ix], ix)), static_cast<float>(decode(r + offs[iy], iy)),
                            static_cast<float>(decode(r + offs[iz], iz)));
      c.labels.push_back(il >= 0 ? static_cast<std::int32_t>(decode(r + offs[il], il)) : -1);
    }
  } else {
    throw ParseError(path, line_no, "unsupported PCD DATA '" + data + "' (ascii or binary)");
  }
  for (const auto& p : c.points)
    if (!p.allFinite()) throw ParseError(path, 0, "PCD has a non-finite point");
  return c;
}

world::LabeledCloud readCloudPly(const std::string& path) {
  std::vector<detail::PlyElement> els;
  world::LabeledCloud c;
  int vx = -1, vy = -1, vz = -1, vl = -1;
  std::size_t vel = static_cast<std::size_t>(-1);
  bool inited = false;
  detail::readPly(path, els, [&](std::size_t e, std::size_t, const std::vector<double>& vals) {
    if (!inited) {
      for (std::size_t i = 0; i < els.size(); ++i)
        if (els[i].name == "vertex") {
          vel = i;
          vx = els[i].find("x"); vy = els[i].find("y"); vz = els[i].find("z");
          vl = els[i].find("object_id");
          if (vl < 0) vl = els[i].find("label");
          for (const auto& p : els[i].props)
            if (!p.count_type.empty()) throw ParseError(path, 0, "PLY vertex lists are not supported");
        }
      if (vx < 0 || vy < 0 || vz < 0) throw ParseError(path, 0, "PLY vertex lacks x, y or z");
      inited = true;
    }
    if (e != vel) return;
    const Eigen::Vector3f p(static_cast<float>(vals[vx]), static_cast<float>(vals[vy]), static_cast<float>(vals[vz]));
    if (!p.allFinite()) throw ParseError(path, 0, "PLY has a non-finite point");
    c.points.push_back(p);
    c.labels.push_back(vl >= 0 ? static_cast<std::int32_t>(vals[vl]) : -1);
  });
  return c;
}

}  // namespace

void writePcd(const std::string& path, const world::LabeledCloud& cloud) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw IoError(path + ": cannot write");
  std::fprintf(f,
               "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z label\n"
               "SIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\nWIDTH %zu\nHEIGHT 1\n"
               "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %zu\nDATA binary\n",
               cloud.size(), cloud.size());
  const auto buf = records(cloud);
  writeAll(f, buf.data(), buf.size(), path);
  if (std::fclose(f) != 0) throw IoError(path + ": write failed");
}

void writeCloudPly(const std::string& path, const world::LabeledCloud& cloud) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw IoError(path + ": cannot write");
  std::fprintf(f,
               "ply\nformat binary_little_endian 1.0\ncomment ess labelled cloud, metres\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
               "property int object_id\nend_header\n",
               cloud.size());
  const auto buf = records(cloud);
  writeAll(f, buf.data(), buf.size(), path);
  if (std::fclose(f) != 0) throw IoError(path + ": write failed");
}

world::LabeledCloud readCloud(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext == "pcd" || ext == "PCD") return readPcd(path);
  if (ext == "ply" || ext == "PLY") return readCloudPly(path);
  throw IoError(path + ": unknown point-cloud format (expected .pcd or .ply)");
}

}  // namespace ess::io
