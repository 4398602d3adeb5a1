#include "ess/io/csv.hpp"

#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"

namespace ess::io {

std::string csvField(const std::string& value) {
  if (value.find_first_of(",\"\r\n") == std::string::npos) return value;
  std::string q = "\"";
  for (char c : value) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

std::string csvRow(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (k) line += ',';
    line += csvField(fields[k]);
  }
  return line + "\n";
}

std::vector<std::vector<std::string>> parseCsv(const std::string& text, const std::string& source,
                                               std::vector<int>* row_lines) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, after_quote = false, any = false;
  int line = 1, row_line = 1;
  auto endField = [&] {
    row.push_back(field);
    field.clear();
    quoted = after_quote = false;
  };
  auto endRow = [&] {
    if (any || !row.empty()) {
      endField();
      rows.push_back(std::move(row));
      if (row_lines) row_lines->push_back(row_line);
    }
    row.clear();
    field.clear();
    any = quoted = after_quote = false;
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
          after_quote = true;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == ',') {
      endField();
      any = true;
    } else if (c == '\n' || (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n')) {
      if (c == '\r') ++i;
      endRow();
      row_line = ++line;
    } else if (after_quote) {
      throw ParseError(source, row_line, "text after a closing quote");
    } else if (c == '"' && field.empty()) {
      quoted = any = true;
    } else {
      field += c;
      any = true;
    }
  }
  if (quoted) throw ParseError(source, row_line, "a quoted field is not closed");
  endRow();
  return rows;
}

std::vector<std::vector<std::string>> readCsvFile(const std::string& path, std::vector<int>* row_lines) {
  return parseCsv(readFile(path), path, row_lines);
}

}  // namespace ess::io
