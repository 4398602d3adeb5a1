#include "ply_codec.hpp"

#include <cmath>
#include <sstream>

namespace ess::io::detail {

int PlyElement::find(const std::string& n) const {
  for (std::size_t i = 0; i < props.size(); ++i)
    if (props[i].name == n) return static_cast<int>(i);
  return -1;
}

PlyHeader readPlyHeader(DataFile& file) {
  const std::string& path = file.path();
  file.readHeader("end_header", false);
  HeaderLines h{file.head()};
  std::string line;
  if (!h.next(line) || line != "ply") throw ParseError(path, 1, "not a PLY file (no 'ply' magic)");
  PlyHeader out;
  bool ended = false;
  while (h.next(line)) {
    std::istringstream s(line);
    std::string kw;
    s >> kw;
    if (kw == "format") {
      s >> out.format;
      if (out.format != "ascii" && out.format != "binary_little_endian")
        throw ParseError(path, h.line_no, "unsupported PLY format '" + out.format + "'");
      out.format_line = h.line_no;
    } else if (kw == "comment") {
      std::string rest;
      std::getline(s, rest);
      out.comments.push_back({rest, h.line_no});
    } else if (kw == "obj_info" || kw.empty()) {
      continue;
    } else if (kw == "element") {
      PlyElement e;
      std::string tok;
      s >> e.name >> tok;
      e.count = parseCount(tok, path, h.line_no, "element count");
      e.line = h.line_no;
      out.elements.push_back(e);
    } else if (kw == "property") {
      if (out.elements.empty()) throw ParseError(path, h.line_no, "property before any element");
      PlyProperty p;
      p.line = h.line_no;
      std::string t;
      s >> t;
      if (t == "list") {
        std::string ct, it;
        s >> ct >> it >> p.name;
        p.count_type = plyTy(ct);
        p.type = plyTy(it);
        if (p.count_type == Ty::Bad || p.type == Ty::Bad) throw ParseError(path, h.line_no, "unknown PLY list type");
        if (p.count_type == Ty::F32 || p.count_type == Ty::F64)  // a NaN count was cast to an integer (found by fuzzing)
          throw ParseError(path, h.line_no, "a PLY list's length type must be an integer type, not '" + ct + "'");
      } else {
        s >> p.name;
        p.type = plyTy(t);
        if (p.type == Ty::Bad) throw ParseError(path, h.line_no, "unknown PLY type '" + t + "'");
      }
      out.elements.back().props.push_back(p);
    } else if (kw == "end_header") {
      ended = true;
      out.end_line = h.line_no;
      break;
    } else {
      throw ParseError(path, h.line_no, "unexpected PLY header keyword '" + kw + "'");
    }
  }
  if (!ended) throw ParseError(path, h.line_no, "PLY header has no end_header");
  for (const auto& e : out.elements)  // 2e11 items of nothing kept the reader busy for hours (found by fuzzing)
    if (e.props.empty() && e.count > 0)
      throw ParseError(path, e.line, "PLY element '" + e.name + "' has " + std::to_string(e.count) + " items but no property");
  if (out.format.empty()) throw ParseError(path, h.line_no, "PLY header has no format line");
  out.data_offset = h.pos;
  return out;
}

namespace {

constexpr long long kMaxListLength = 1000;

// A list's length as read (a double): an integer in [0, kMaxListLength], else -1. Tested before
// the cast, which is undefined for NaN or out-of-range values.
long long listLength(double v) {
  return v >= 0 && v <= static_cast<double>(kMaxListLength) && v == std::floor(v) ? static_cast<long long>(v) : -1;
}

void readAscii(const std::string& path, const std::string& data, int first_line, const PlyHeader& h,
               const std::function<void(std::size_t, std::size_t, const std::vector<double>&)>& on_item) {
  HeaderLines lines{data};
  lines.line_no = first_line - 1;
  std::string line;
  std::vector<double> vals;
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const auto& e = h.elements[ei];
    for (std::size_t it = 0; it < e.count; ++it) {
      vals.clear();
      if (!lines.next(line)) throw ParseError(path, lines.line_no, "PLY ends early in element '" + e.name + "'");
      std::istringstream s(line);
      for (const auto& p : e.props) {
        double v;
        if (!(s >> v)) throw ParseError(path, lines.line_no, "bad or missing value for '" + p.name + "'");
        vals.push_back(v);
        if (p.isList()) {
          const long long n = listLength(v);
          if (n < 0) throw ParseError(path, lines.line_no, "bad list length");
          for (long long k = 0; k < n; ++k) {
            if (!(s >> v)) throw ParseError(path, lines.line_no, "list shorter than its length");
            vals.push_back(v);
          }
        }
      }
      on_item(ei, it, vals);
    }
  }
}

void readBinary(const std::string& path, const std::string& data, const PlyHeader& h,
                const std::function<void(std::size_t, std::size_t, const std::vector<double>&)>& on_item) {
  std::size_t pos = 0;
  std::vector<double> vals;
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const auto& e = h.elements[ei];
    for (std::size_t it = 0; it < e.count; ++it) {
      vals.clear();
      for (const auto& p : e.props) {
        const Ty t0 = p.isList() ? p.count_type : p.type;
        const std::size_t sz = static_cast<std::size_t>(tySize(t0));
        if (data.size() - pos < sz)
          throw ParseError(path, 0, "binary PLY ends early in element '" + e.name + "' item " + std::to_string(it));
        const double v = decode(data.data() + pos, t0);
        pos += sz;
        vals.push_back(v);
        if (p.isList()) {
          const long long n = listLength(v);
          if (n < 0) throw ParseError(path, 0, "bad list length in element '" + e.name + "'");
          const std::size_t isz = static_cast<std::size_t>(tySize(p.type));
          if (data.size() - pos < isz * static_cast<std::size_t>(n)) throw ParseError(path, 0, "binary PLY ends early in a list");
          for (long long k = 0; k < n; ++k, pos += isz) vals.push_back(decode(data.data() + pos, p.type));
        }
      }
      on_item(ei, it, vals);
    }
  }
}

}  // namespace

void readPlyItems(DataFile& file, const PlyHeader& h,
                  const std::function<void(std::size_t, std::size_t, const std::vector<double>&)>& on_item) {
  file.startData(h.data_offset);
  const std::string data = file.rest();
  if (h.format == "ascii") readAscii(file.path(), data, h.end_line + 1, h, on_item);
  else readBinary(file.path(), data, h, on_item);
}

RecordLayout plyVertexRecords(const std::string& path, const PlyHeader& h) {
  RecordLayout l;
  if (h.elements.empty()) return l;
  const PlyElement& v = h.elements.front();
  if (v.name != "vertex") throw ParseError(path, v.line, "the first PLY element must be 'vertex'");
  for (const auto& p : v.props) {
    if (p.isList()) throw ParseError(path, p.line, "list properties in 'vertex' are not supported");
    const Field f{static_cast<long>(l.rec), p.type};
    if (p.name == "x") l.fx = f;
    else if (p.name == "y") l.fy = f;
    else if (p.name == "z") l.fz = f;
    else if (p.name == "object_id" || (p.name == "label" && l.fl.offset < 0)) l.fl = f;
    l.rec += static_cast<std::size_t>(tySize(p.type));
  }
  l.count = v.count;
  l.data_offset = h.data_offset;
  return l;
}

std::string plyHeader(const std::vector<std::string>& comments, const std::vector<PlyElementDecl>& elements) {
  std::string s = "ply\nformat binary_little_endian 1.0\n";
  for (const auto& c : comments) s += "comment " + c + "\n";
  for (const auto& e : elements) {
    s += "element " + e.name + " " + std::to_string(e.count) + "\n";
    for (const auto& p : e.properties) s += "property " + p + "\n";
  }
  return s + "end_header\n";
}

PlyElementDecl plyXyzLabelVertices(std::size_t count) {
  return {"vertex", count, {"float x", "float y", "float z", "int object_id"}};
}

}  // namespace ess::io::detail
