#pragma once
// Small helpers of the check job's sources (not installed): printf-formatted numbers, plain cells.

#include "ess/check_job/document.hpp"

#include <cstdio>
#include <string>

namespace ess::checkjob::detail {

/// One number through a printf format ("%.3f").
inline std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// A table cell of plain text.
inline doc::Inline cell(const std::string& s) { return {doc::text(s)}; }

}  // namespace ess::checkjob::detail
