#include "ess/io/sps_csv.hpp"

#include "ess/common/error.hpp"
#include "ess/io/csv.hpp"
#include "ess/io/fs.hpp"

#include <cstdio>
#include <map>
#include <sstream>

namespace ess::io {

namespace {

const char* const kHeader =
    "index,phase,x_m,y_m,path_m,gain,decision_s,scan_file,part,selection_rank,cumulative_coverage,is_start,status,reason";

template <typename T>
std::string optional(const std::optional<T>& v, const char* format) {
  if (!v) return "";
  char b[64];
  std::snprintf(b, sizeof b, format, *v);
  return b;
}

// One data line's columns by header name.
class Fields {
 public:
  Fields(const std::map<std::string, std::size_t>& columns, std::vector<std::string> values, const std::string& path,
         int line)
      : columns_(columns), values_(std::move(values)), path_(path), line_(line) {}

  // The text of column `name`, empty when the file has no such column.
  std::string text(const std::string& name) const {
    const auto it = columns_.find(name);
    return it == columns_.end() || it->second >= values_.size() ? std::string() : values_[it->second];
  }
  template <typename T>
  std::optional<T> number(const std::string& name) const {
    const std::string t = text(name);
    if (t.empty()) return std::nullopt;
    try {
      std::size_t used = 0;
      const double v = std::stod(t, &used);
      if (used == t.size()) return static_cast<T>(v);
    } catch (const std::exception&) {
    }
    throw ParseError(path_, line_, name + " = '" + t + "' is not a number");
  }
  template <typename T>
  T required(const std::string& name) const {
    const auto v = number<T>(name);
    if (!v) throw ParseError(path_, line_, "no " + name + " value");
    return *v;
  }

 private:
  const std::map<std::string, std::size_t>& columns_;
  std::vector<std::string> values_;
  const std::string& path_;
  int line_;
};

SpsRow parseRow(const Fields& f) {
  SpsRow r;
  r.index = f.required<int>("index");
  r.phase = f.text("phase");
  r.xy = {f.required<double>("x_m"), f.required<double>("y_m")};
  r.path_m = f.number<double>("path_m");
  r.gain = f.number<std::size_t>("gain");
  r.decision_s = f.number<double>("decision_s");
  r.scan_file = f.text("scan_file");
  r.part = f.number<int>("part").value_or(-1);
  r.selection_rank = f.number<int>("selection_rank");
  r.cumulative_coverage = f.number<double>("cumulative_coverage");
  const std::string s = f.text("is_start");
  if (!s.empty()) r.is_start = s == "yes";
  r.status = f.text("status");
  r.reason = f.text("reason");
  return r;
}

}  // namespace

std::string formatSpsCsv(const std::vector<SpsRow>& rows) {
  std::ostringstream out;
  out << kHeader << "\n";
  char b[128];
  for (const auto& r : rows) {
    std::snprintf(b, sizeof b, "%d,%s,%.4f,%.4f,", r.index, csvField(r.phase).c_str(), r.xy.x(), r.xy.y());
    out << b << optional(r.path_m, "%.3f") << "," << optional(r.gain, "%zu") << "," << optional(r.decision_s, "%.4f")
        << "," << csvField(r.scan_file) << "," << r.part << "," << optional(r.selection_rank, "%d") << ","
        << optional(r.cumulative_coverage, "%.6f") << "," << (r.is_start ? (*r.is_start ? "yes" : "no") : "") << "," << csvField(r.status) << ","
        << csvField(r.reason) << "\n";
  }
  return out.str();
}

void writeSpsCsv(const std::string& path, const std::vector<SpsRow>& rows) { writeFileAtomic(path, formatSpsCsv(rows)); }

std::vector<SpsRow> readSpsCsv(const std::string& path) {
  std::vector<int> lines;
  const auto table = readCsvFile(path, &lines);
  if (table.empty()) throw ParseError(path, 1, "empty file (expected a header row)");
  std::map<std::string, std::size_t> columns;
  const auto& names = table[0];
  for (std::size_t k = 0; k < names.size(); ++k) columns[names[k]] = k;
  for (const char* need : {"index", "x_m", "y_m"})
    if (!columns.count(need)) throw ParseError(path, 1, std::string("no column '") + need + "' in the header");
  std::vector<SpsRow> rows;
  for (std::size_t n = 1; n < table.size(); ++n)
    rows.push_back(parseRow(Fields(columns, table[n], path, lines[n])));
  return rows;
}

}  // namespace ess::io
