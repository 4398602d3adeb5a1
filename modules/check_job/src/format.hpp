#pragma once
// Small helpers of the check job's sources (not installed): printf-formatted numbers, plain cells.

#include "ess/check/classify.hpp"
#include "ess/check_job/document.hpp"

#include <cstdio>
#include <string>

namespace ess::checkjob::detail {

using doc::Inline;
using doc::text;

/// One number through a printf format ("%.3f").
inline std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// A table cell of plain text.
inline Inline cell(const std::string& s) { return {text(s)}; }

/// A confusion matrix as the thesis writes it: "TN FP / FN TP".
inline std::string matrixText(const check::Confusion& m) {
  return std::to_string(m.tn) + " " + std::to_string(m.fp) + " / " + std::to_string(m.fn) + " " + std::to_string(m.tp);
}

}  // namespace ess::checkjob::detail
