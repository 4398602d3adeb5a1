#pragma once
// params/check.ini -> CheckParams, through the configuration layer (declared once; unknown keys
// and out-of-range values are errors naming FILE:LINE); everything else gets the struct.

#include "ess/check/config.hpp"
#include "ess/common/params.hpp"

#include <string>

namespace ess::checkjob {

/// params/check.ini: [check] (the algorithm, ess::check::CheckConfig) and [report].
struct CheckParams {
  check::CheckConfig check;
  double report_threshold_m = 0.02;  ///< threshold of the shifted list at the top of the report
  double report_border_m = 0.02;     ///< border of the headline accuracy (with ground truth)
};

/// Declares [check] and [report].
void declare(params::Schema& s, CheckParams& p);

/// Reads an INI file; every bad value is an ess::ParseError naming the file, line and key.
CheckParams readCheckParams(const std::string& path);

}  // namespace ess::checkjob
