#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// Issue #16 item 3: the simulated mission in the cell world (params/deploy/sim.ini through
/// ess-launch, 8 SPs, light sensors as the mission tests) in a private network namespace, under
/// faults: 10 % of the messages lost on every channel and one random SIGKILL per 600 simulated
/// seconds (the case, `faults.*`, several tries), the same with one kill per 60 s
/// (`faults_stress.*`: the 8-SP mission lasts about 140 simulated seconds, so 600 s kills it in
/// only some tries), beside the same mission without faults (`faults.baseline_*`). Each try is
/// judged by report::auditMissionRun: completed (END OF EXPERIMENT, the deployment ended by the
/// controller, no contact, every scan of the journal present once with a valid checksum and the
/// localization's pose within 0.1 m of the truth, none where a timeout left the robot; a scan of
/// the FSM's recovery after STUCK is counted as `recovery_scans`), scans lost, taken twice, their
/// pose error.
Json benchFaults(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
