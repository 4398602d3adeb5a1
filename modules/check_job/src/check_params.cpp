// params/check.ini -> CheckParams, declared once: [check] (ess::check::declare) and [report].
#include "ess/check_job/check_params.hpp"

#include "ess/io/params_file.hpp"

namespace ess::checkjob {

void declare(params::Schema& s, CheckParams& p) {
  check::declare(s, p.check);
  s.section("report", "The report's headline (report.md, report.html, summary.json).");
  s.number("threshold_m", p.report_threshold_m, "m", params::positive(), "threshold of the list of shifted objects that opens the report");
  s.number("border_m", p.report_border_m, "m", params::positive(),
           "border of the headline keys check.accuracy@T and check.sensitivity@T (with a ground truth)");
}

CheckParams readCheckParams(const std::string& path) { return io::readParams<CheckParams>(path); }

}  // namespace ess::checkjob
