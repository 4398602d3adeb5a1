#pragma once
// CSV as RFC 4180 has it, for every CSV file the project writes and reads (ground_truth.csv,
// sps.csv, paths.csv, candidates.csv, metrics.csv, results.csv): fields separated by ',', rows
// by "\n"; a field holding ',', '"', CR or LF is written in double quotes with each '"' doubled.
// The reader takes "\n" or "\r\n" and skips empty lines.

#include <string>
#include <vector>

namespace ess::io {

/// One field, quoted when it needs to be.
std::string csvField(const std::string& value);
/// One row: the fields joined by ',' and a final "\n".
std::string csvRow(const std::vector<std::string>& fields);

/// Every non-empty row of `text`; with `row_lines`, also the line each row begins on (1-based).
/// Throws ess::ParseError naming `source` and the row's first line for an unterminated quoted
/// field or text after a closing quote.
std::vector<std::vector<std::string>> parseCsv(const std::string& text, const std::string& source = "CSV",
                                               std::vector<int>* row_lines = nullptr);
/// parseCsv of a file's content; ess::IoError when it cannot be read.
std::vector<std::vector<std::string>> readCsvFile(const std::string& path, std::vector<int>* row_lines = nullptr);

}  // namespace ess::io
