#pragma once
// params/check.ini -> CheckParams. The only place that reads the check's INI (the configuration
// layer will replace it); everything else gets the struct.

#include "ess/check/config.hpp"

#include <string>

namespace ess::checkjob {

/// params/check.ini: [check] (the algorithm, ess::check::CheckConfig) and [report].
struct CheckParams {
  check::CheckConfig check;
  double report_threshold_m = 0.02;  ///< threshold of the shifted list at the top of the report
  double report_border_m = 0.02;     ///< border of the headline accuracy (with ground truth)
};

/// Reads an INI file; every bad value is an ess::ParseError naming the file, section and key.
CheckParams readCheckParams(const std::string& path);

}  // namespace ess::checkjob
