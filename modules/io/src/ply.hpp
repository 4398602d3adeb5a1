#pragma once
// Minimal PLY reader shared by mesh and cloud reading (ascii, binary_little_endian).

#include "ess/common/error.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace ess::io::detail {

struct PlyProperty {
  std::string name;
  std::string type;        // scalar type, or the item type of a list
  std::string count_type;  // non-empty for lists
};
struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> props;
  int find(const std::string& n) const {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == n) return static_cast<int>(i);
    return -1;
  }
};

inline int plyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

inline double plyDecode(const char* p, const std::string& t) {
  if (t == "char" || t == "int8") { std::int8_t v; std::memcpy(&v, p, 1); return v; }
  if (t == "uchar" || t == "uint8") { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
  if (t == "short" || t == "int16") { std::int16_t v; std::memcpy(&v, p, 2); return v; }
  if (t == "ushort" || t == "uint16") { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
  if (t == "int" || t == "int32") { std::int32_t v; std::memcpy(&v, p, 4); return v; }
  if (t == "uint" || t == "uint32") { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
  if (t == "float" || t == "float32") { float v; std::memcpy(&v, p, 4); return v; }
  double v; std::memcpy(&v, p, 8); return v;
}

/// Reads a PLY file; calls `on_item(element_index, item_index, values)` for every element item,
/// `values` holding scalars in property order and, for list properties, the list items appended
/// after a count (as in the file). Throws ParseError with the header line or the item.
inline void readPly(const std::string& path, std::vector<PlyElement>& elements,
                    const std::function<void(std::size_t, std::size_t, const std::vector<double>&)>& on_item) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open");
  std::string line;
  int line_no = 0;
  std::string format;
  auto next = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  if (!next() || line != "ply") throw ParseError(path, 1, "not a PLY file (no 'ply' magic)");
  while (true) {
    if (!next()) throw ParseError(path, line_no, "PLY header has no end_header");
    std::istringstream s(line);
    std::string kw;
    s >> kw;
    if (kw == "format") {
      s >> format;
      if (format != "ascii" && format != "binary_little_endian")
        throw ParseError(path, line_no, "unsupported PLY format '" + format + "'");
    } else if (kw == "element") {
      PlyElement e;
      long long c = -1;
      s >> e.name >> c;
      if (c < 0) throw ParseError(path, line_no, "bad element count");
      e.count = static_cast<std::size_t>(c);
      elements.push_back(e);
    } else if (kw == "property") {
      if (elements.empty()) throw ParseError(path, line_no, "property before any element");
      PlyProperty p;
      std::string t;
      s >> t;
      if (t == "list") {
        s >> p.count_type >> p.type >> p.name;
        if (!plyTypeSize(p.count_type) || !plyTypeSize(p.type))
          throw ParseError(path, line_no, "unknown PLY list type");
      } else {
        p.type = t;
        s >> p.name;
        if (!plyTypeSize(p.type)) throw ParseError(path, line_no, "unknown PLY type '" + t + "'");
      }
      elements.back().props.push_back(p);
    } else if (kw == "end_header") {
      break;
    } else if (kw == "comment" || kw == "obj_info" || kw.empty()) {
      continue;
    } else {
      throw ParseError(path, line_no, "unexpected PLY header keyword '" + kw + "'");
    }
  }
  if (format.empty()) throw ParseError(path, line_no, "PLY header has no format line");
  std::vector<double> vals;
  const bool ascii = format == "ascii";
  for (std::size_t ei = 0; ei < elements.size(); ++ei) {
    const auto& e = elements[ei];
    for (std::size_t it = 0; it < e.count; ++it) {
      vals.clear();
      if (ascii) {
        if (!next()) throw ParseError(path, line_no, "PLY ends early in element '" + e.name + "'");
        std::istringstream s(line);
        for (const auto& p : e.props) {
          double v;
          if (!(s >> v)) throw ParseError(path, line_no, "bad or missing value for '" + p.name + "'");
          vals.push_back(v);
          if (!p.count_type.empty()) {
            const long long n = static_cast<long long>(v);
            if (n < 0 || n > 1000) throw ParseError(path, line_no, "bad list length");
            for (long long k = 0; k < n; ++k) {
              if (!(s >> v)) throw ParseError(path, line_no, "list shorter than its length");
              vals.push_back(v);
            }
          }
        }
      } else {
        char buf[8];
        for (const auto& p : e.props) {
          const std::string& t0 = p.count_type.empty() ? p.type : p.count_type;
          const int sz = plyTypeSize(t0);
          if (!in.read(buf, sz))
            throw ParseError(path, 0, "binary PLY ends early in element '" + e.name + "' item " + std::to_string(it));
          const double v = plyDecode(buf, t0);
          vals.push_back(v);
          if (!p.count_type.empty()) {
            const long long n = static_cast<long long>(v);
            if (n < 0 || n > 1000) throw ParseError(path, 0, "bad list length in element '" + e.name + "'");
            const int isz = plyTypeSize(p.type);
            for (long long k = 0; k < n; ++k) {
              if (!in.read(buf, isz)) throw ParseError(path, 0, "binary PLY ends early in a list");
              vals.push_back(plyDecode(buf, p.type));
            }
          }
        }
      }
      on_item(ei, it, vals);
    }
  }
}

}  // namespace ess::io::detail
