#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// One offline mission of the Sec. 4.2.3 world (params/experiments/sec_4_2_3.ini: the medium
/// disturbed factory, seed 1, Ang comb 0, sensors at 1 m, 30 scans, scans not saved; the pk15
/// variant: ESS with 15 PK SPs) through `ess-offline sweep --run`: seconds and where they went
/// (simulation, integration, static estimate, gain, scoring).
Json benchOfflineMission(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
