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
/// ess-launch with `for_s` wall seconds at most.
inline void startShortMission(ShortMission& m, int for_s = 400) {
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
  m.launcher = startTool("ess-launch", {m.dir / "sim.ini", "--run-dir", m.run, "--for-s", std::to_string(for_s), "--set",
                                        "bin=" + bin + ",params=" + nodes + ",ess_params=" + ess_ini + ",world=" + cell +
                                            ",prior=" + cell + ",markers=" + src + "/params/markers/cell.ini"},
                         m.dir / "launch.out");
}

/// The checks every finished mission must pass (into `r`); `min_scans` scans at least.
inline void checkFinishedMission(Report& r, const std::string& run, std::size_t min_scans) {
  namespace fs = std::filesystem;
  const std::string launch_log = slurp(run + "/logs/ess-launch.log");
  r.check(launch_log.find("controller: exited with status 0: it ends the deployment") != std::string::npos,
          "the controller did not end the deployment:\n" + launch_log);
  if (r.failed()) return;
  std::vector<std::string> logs;
  for (const auto& e : fs::directory_iterator(run))
    if (std::regex_match(e.path().filename().string(), std::regex("lcm(\\.[0-9]+)?\\.log"))) logs.push_back(e.path());
  std::sort(logs.begin(), logs.end(), [](const std::string& a, const std::string& b) { return a.size() != b.size() ? a.size() < b.size() : a < b; });
  const auto L = report::readMissionLog(logs);
  r.check(L.reached_end, "no END_OF_EXPERIMENT in the log; last state " + L.final_state);
  r.check(L.contacts == 0, std::to_string(L.contacts) + " contacts with the hall");
  r.check(L.scans.size() >= min_scans, std::to_string(L.scans.size()) + " scans");
  std::set<std::string> paths;
  for (const auto& s : L.scans) {
    r.check(paths.insert(s.path).second, "scan announced twice: " + s.path);
    if (!fs::exists(s.path)) {
      r.check(false, "missing scan " + s.path);
      continue;
    }
    const auto scan = io::readScan(s.path);
    r.check(bridge::scanChecksum(scan) == scan.meta.at("checksum"), "bad checksum: " + s.path);
    r.check(scan.pose_kind == io::PoseKind::Estimated, "the scan's pose is not the localization's: " + s.path);
    const auto truth = io::readScanTruth(io::truthPathOf(s.path));
    const double off = (scan.pose.translation() - truth.pose.translation()).norm();
    r.check(off < 0.1, s.path + ": the localization's pose is " + std::to_string(off) + " m from the truth");
  }
  std::size_t files = 0, partial = 0;
  for (const auto& e : fs::directory_iterator(run + "/scans")) {
    files += e.path().extension() == ".pcd";
    partial += e.path().filename().string().find(".tmp-") != std::string::npos;
  }
  r.check(files == L.scans.size(), std::to_string(files) + " scan files for " + std::to_string(L.scans.size()) + " SCAN_DONE");
  r.check(partial == 0, std::to_string(partial) + " partial scan files left");
  // Every scan where it was meant: at the start or at its SP reached, none after a timeout
  // (a restarted process must not leave the controller waiting for it).
  const std::string journal = run + "/controller/controller.journal.json";
  r.check(fs::exists(journal), "no controller journal");
  if (!fs::exists(journal)) return;
  const auto j = Json::parse(io::readFile(journal));
  for (const auto& s : j.at("scans")) {
    const std::string note = s.at("note").get<std::string>();
    r.check(note == "start" || note == "reached", "a scan where the robot stood: " + note);
  }
}

}  // namespace ess::test
