#pragma once
// The short simulated mission of params/deploy/sim.ini in the cell world (issue #15), shared by
// the multi-process mission tests: it starts ess-launch in the calling (private) network
// namespace, and checks what every such mission must end with: the controller ended the
// deployment after END OF EXPERIMENT, no contact, every scan announced once, present once, with
// a valid checksum and the localization's pose, and taken at the start or at its SP reached.
#include "ess/bridge/convert.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/mission_report/mission_report.hpp"
#include "netns.hpp"
#include "test_util.hpp"

#include <filesystem>
#include <regex>
#include <set>
#include <string>

namespace ess::test {

struct ShortMission {
  TempDir dir;
  std::string run;     ///< the run directory
  pid_t launcher = -1;
};

/// Starts the short cell-world mission (3 SPs, 2 of them PK; light sensors, 2 s scans) under
/// ess-launch with `for_s` wall seconds at most; `faults` ("KEY=VALUE,...") goes to --fault;
/// `resume`: `--resume` in the same run directory.
inline void startShortMission(ShortMission& m, int for_s = 400, const std::string& faults = "", bool resume = false) {
  const std::string src = ESS_SOURCE_DIR, bin = ESS_BIN_DIR;
  const std::string nodes = paramsOverriding(src + "/params/deploy/mission.ini", m.dir.str(), "mission.ini",
                                             {{"controller", "max_sps", "3"},
                                              {"leica", "duration_s", "2"},
                                              {"renderer", "camera_period_ms", "1000"},
                                              {"scanner.lidar", "pattern", "grid"},
                                              {"scanner.lidar", "h_res_deg", "1.0"},
                                              {"scanner.lidar", "v_res_deg", "2.0"},
                                              {"scanner.terrestrial", "h_res_deg", "1.0"},
                                              {"scanner.terrestrial", "v_res_deg", "1.0"}});
  const std::string ess_ini = paramsOverriding(src + "/params/ess.ini", m.dir.str(), "ess.ini",
                                               {{"pk", "max_sps", "2"}, {"offline", "pk_sps", "2"}, {"offline", "total_scans", "3"}});
  std::string d = slurp(src + "/params/deploy/sim.ini");
  d = std::regex_replace(d, std::regex("\\[deploy\\]\n"), "[deploy]\nroot = " + src + "\n");
  writeText(m.dir / "sim.ini", d);
  m.run = m.dir / "run";
  const std::string cell = src + "/datasets/worlds/cell";
  std::vector<std::string> args = {m.dir / "sim.ini", "--run-dir", m.run, "--for-s", std::to_string(for_s), "--set",
                                   "bin=" + bin + ",params=" + nodes + ",ess_params=" + ess_ini + ",world=" + cell +
                                       ",prior=" + cell + ",markers=" + src + "/params/markers/cell.ini"};
  if (!faults.empty()) args.push_back("--fault=" + faults);
  if (resume) args.push_back("--resume");
  m.launcher = startTool("ess-launch", args, m.dir / (resume ? "launch-resume.out" : "launch.out"));
}

/// The checks every finished mission must pass (into `r`); `min_scans` scans at least
/// (report::auditMissionRun, which the `faults` benchmark also applies).
inline void checkFinishedMission(Report& r, const std::string& run, std::size_t min_scans) {
  const auto a = report::auditMissionRun(run, min_scans);
  for (const auto& p : a.problems) r.check(false, p);
  if (!a.ended_deployment) r.check(false, slurp(run + "/logs/ess-launch.log"));
}

}  // namespace ess::test
