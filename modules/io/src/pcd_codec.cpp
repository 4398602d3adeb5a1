#include "pcd_codec.hpp"

#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace ess::io::detail {

PcdHeader readPcdHeader(DataFile& file) {
  const std::string& path = file.path();
  file.readHeader("DATA", true);
  HeaderLines h{file.head()};
  PcdHeader out;
  std::string line;
  bool have_data = false;
  while (h.next(line)) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      out.comments.push_back(line.substr(1));
      continue;
    }
    std::istringstream s(line);
    std::string kw, tok;
    s >> kw;
    try {
      if (kw == "VERSION") continue;
      if (kw == "FIELDS") { while (s >> tok) out.fields.push_back(tok); }
      else if (kw == "SIZE") { while (s >> tok) out.sizes.push_back(static_cast<int>(parseCount(tok, path, h.line_no, "SIZE"))); }
      else if (kw == "TYPE") { while (s >> tok) out.types.push_back(tok.size() == 1 ? tok[0] : '?'); }
      else if (kw == "COUNT") { while (s >> tok) out.counts.push_back(static_cast<int>(parseCount(tok, path, h.line_no, "COUNT"))); }
      else if (kw == "WIDTH") { s >> tok; out.width = static_cast<long long>(parseCount(tok, path, h.line_no, "WIDTH")); }
      else if (kw == "HEIGHT") { s >> tok; out.height = static_cast<long long>(parseCount(tok, path, h.line_no, "HEIGHT")); }
      else if (kw == "POINTS") { s >> tok; out.points = static_cast<long long>(parseCount(tok, path, h.line_no, "POINTS")); }
      else if (kw == "VIEWPOINT") {
        out.viewpoint.clear();
        while (s >> tok) {  // strtod: "nan" and "inf" are numbers here, caught by the scan reader
          char* end = nullptr;
          const double v = std::strtod(tok.c_str(), &end);
          if (end == tok.c_str() || *end != '\0') throw ParseError(path, h.line_no, "VIEWPOINT: '" + tok + "' is not a number");
          out.viewpoint.push_back(v);
        }
        out.viewpoint_line = h.line_no;
      } else if (kw == "DATA") {
        s >> out.data;
        out.data_line = h.line_no;
        if (out.data != "ascii" && out.data != "binary" && out.data != "binary_compressed")
          throw ParseError(path, h.line_no, "unsupported PCD DATA '" + out.data + "' (ascii, binary or binary_compressed)");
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
  long long cells = 0;  // every reader compares WIDTH x HEIGHT with POINTS (found by fuzzing)
  if (out.width >= 0 && out.height >= 0 && __builtin_mul_overflow(out.width, out.height, &cells))
    throw ParseError(path, out.data_line, "PCD WIDTH x HEIGHT is beyond 64 bits");
  if (out.counts.empty()) out.counts.assign(out.fields.size(), 1);
  if (out.fields.empty() || out.fields.size() != out.sizes.size() || out.fields.size() != out.types.size() ||
      out.fields.size() != out.counts.size())
    throw ParseError(path, h.line_no, "PCD header lacks consistent FIELDS/SIZE/TYPE/COUNT");
  out.data_offset = h.pos;
  return out;
}

RecordLayout pcdRecords(const std::string& path, const PcdHeader& h) {
  RecordLayout l;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const Ty t = pcdTy(h.types[i], h.sizes[i]);
    if (t == Ty::Bad || h.counts[i] < 1) throw ParseError(path, h.data_line, "unsupported PCD field '" + h.fields[i] + "'");
    const Field f{static_cast<long>(l.rec), t};
    const bool scalar = h.counts[i] == 1;
    if (h.fields[i] == "x" && scalar) l.fx = f;
    else if (h.fields[i] == "y" && scalar) l.fy = f;
    else if (h.fields[i] == "z" && scalar) l.fz = f;
    else if ((h.fields[i] == "label" || h.fields[i] == "object_id") && scalar && l.fl.offset < 0) l.fl = f;
    l.rec += static_cast<std::size_t>(h.sizes[i]) * static_cast<std::size_t>(h.counts[i]);
  }
  if (l.fx.offset < 0 || l.fy.offset < 0 || l.fz.offset < 0) throw ParseError(path, h.data_line, "PCD has no x y z fields");
  l.count = h.points < 0 ? 0 : static_cast<std::size_t>(h.points);
  l.data_offset = h.data_offset;
  return l;
}

std::size_t pcdValueIndex(const PcdHeader& h, std::size_t f) {
  std::size_t k = 0;
  for (std::size_t i = 0; i < f; ++i) k += static_cast<std::size_t>(h.counts[i]);
  return k;
}

void readPcdAscii(DataFile& file, const PcdHeader& h, const std::function<void(std::size_t, const std::vector<double>&)>& on_point) {
  file.startData(h.data_offset);
  const std::string data = file.rest();
  HeaderLines lines{data};
  lines.line_no = h.data_line;
  std::size_t values = 0;
  for (int c : h.counts) values += static_cast<std::size_t>(c);
  const std::size_t n = h.points < 0 ? 0 : static_cast<std::size_t>(h.points);
  std::string line;
  std::vector<double> vals;
  for (std::size_t i = 0; i < n; ++i) {
    if (!lines.next(line)) throw ParseError(file.path(), lines.line_no, "PCD has fewer points than POINTS");
    std::istringstream s(line);
    vals.clear();
    double v;
    while (s >> v) vals.push_back(v);
    if (vals.size() < values) throw ParseError(file.path(), lines.line_no, "PCD point has too few values");
    on_point(i, vals);
  }
}

std::string pcdXyzLabelHeader(const std::vector<std::string>& comments, std::size_t count, const std::string& viewpoint) {
  std::string s;
  for (const auto& c : comments) s += "# " + c + "\n";
  s += "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\n";
  s += "WIDTH " + std::to_string(count) + "\nHEIGHT 1\n";
  s += "VIEWPOINT " + viewpoint + "\n";
  return s + "POINTS " + std::to_string(count) + "\nDATA binary\n";
}

}  // namespace ess::io::detail
