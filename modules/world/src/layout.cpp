#include "ess/world/layout.hpp"

#include "ess/common/error.hpp"

#include "ess/common/text.hpp"
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <set>
#include <sstream>

namespace ess::world {
namespace {

using ess::trim;

std::vector<std::string> splitRow(const std::string& line) {
  std::vector<std::string> cols;
  if (line.find('\t') != std::string::npos) {
    std::string cur;
    std::istringstream s(line);
    while (std::getline(s, cur, '\t')) cols.push_back(trim(cur));
    if (!line.empty() && line.back() == '\t') cols.emplace_back();
    // Runs of tabs used for alignment are one separator.
    std::vector<std::string> packed;
    for (auto& c : cols)
      if (!c.empty()) packed.push_back(c);
    return packed;
  }
  std::istringstream s(line);
  std::string tok;
  while (s >> tok) cols.push_back(tok);
  return cols;
}

bool isHeader(const std::string& line) {
  std::string l = line;
  for (auto& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return l.rfind("node name", 0) == 0;
}

double parseNumber(const std::string& tok, const std::string& column, const std::string& source,
                   int line) {
  const char* b = tok.c_str();
  char* end = nullptr;
  const double v = std::strtod(b, &end);
  if (tok.empty() || end == b || *end != '\0')
    throw ParseError(source, line, "column " + column + ": '" + tok + "' is not a number");
  if (!std::isfinite(v))
    throw ParseError(source, line, "column " + column + ": '" + tok + "' is not finite");
  return v;
}

}  // namespace

int Layout::find(const std::string& name) const {
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].name == name) return static_cast<int>(i);
  return -1;
}

std::string templateStem(const std::string& filename) {
  std::string s = filename;
  const auto slash = s.find_last_of('/');
  if (slash != std::string::npos) s = s.substr(slash + 1);
  for (const char* ext : {".obj", ".OBJ", ".ply", ".PLY"}) {
    const std::string e(ext);
    if (s.size() > e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0)
      return s.substr(0, s.size() - e.size());
  }
  return s;
}

Layout parseLayout(std::istream& in, const std::string& source) {
  static const char* kColumns[] = {"Node name", "X", "Y", "Z", "RX", "RY", "RZ", "Filename"};
  Layout layout;
  std::set<std::string> names;
  std::string raw;
  int line_no = 0;
  bool header_seen = false;
  while (std::getline(in, raw)) {
    ++line_no;
    if (line_no == 1 && raw.compare(0, 3, "\xEF\xBB\xBF") == 0) raw.erase(0, 3);  // a UTF-8 BOM (spreadsheet export)
    const std::string line = trim(raw);
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      if (!isHeader(line))
        throw ParseError(source, line_no,
                         "expected the header 'Node name  X  Y  Z  RX  RY  RZ  Filename'");
      header_seen = true;
      continue;
    }
    const auto cols = splitRow(line);
    if (cols.size() != 8)
      throw ParseError(source, line_no,
                       "expected 8 columns (Node name X Y Z RX RY RZ Filename), found " +
                           std::to_string(cols.size()));
    LayoutObject o;
    o.line = line_no;
    o.name = cols[0];
    for (int k = 0; k < 3; ++k) o.xyz[k] = parseNumber(cols[1 + k], kColumns[1 + k], source, line_no);
    for (int k = 0; k < 3; ++k) o.rpy[k] = parseNumber(cols[4 + k], kColumns[4 + k], source, line_no);
    o.filename = cols[7];
    if (!names.insert(o.name).second)
      throw ParseError(source, line_no, "duplicate object name '" + o.name + "'");
    layout.objects.push_back(std::move(o));
  }
  if (!header_seen) throw ParseError(source, 0, "empty layout: no header line");
  return layout;
}

void writeLayout(std::ostream& out, const Layout& layout) {
  out << "Node name\tX [m]\tY [m]\tZ [m]\tRX [rad]\tRY [rad]\tRZ [rad]\tFilename\n";
  auto num = [](double v) {
    std::ostringstream s;
    s << std::setprecision(10) << (std::fabs(v) < 5e-13 ? 0.0 : v);
    return s.str();
  };
  for (const auto& o : layout.objects) {
    out << o.name << '\t' << num(o.xyz.x()) << '\t' << num(o.xyz.y()) << '\t' << num(o.xyz.z())
        << '\t' << num(o.rpy.x()) << '\t' << num(o.rpy.y()) << '\t' << num(o.rpy.z()) << '\t'
        << o.filename << '\n';
  }
}

}  // namespace ess::world
