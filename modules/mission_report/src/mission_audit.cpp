// auditMissionRun: the checks of a finished simulated mission (mission_report.hpp).
#include "ess/bridge/convert.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/mission_report/mission_report.hpp"

#include <algorithm>
#include <filesystem>
#include <set>

namespace ess::report {
namespace fs = std::filesystem;

MissionAudit auditMissionRun(const std::string& run, std::size_t min_scans, double max_pose_error_m, bool recovery_scans_ok) {
  MissionAudit a;
  auto problem = [&](const std::string& p) { a.problems.push_back(p); };
  const std::string launch_log = fs::exists(run + "/logs/ess-launch.log") ? io::readFile(run + "/logs/ess-launch.log") : "";
  a.ended_deployment = launch_log.find("controller: exited with status 0: it ends the deployment") != std::string::npos;
  if (!a.ended_deployment) problem("the controller did not end the deployment (logs/ess-launch.log)");
  MissionLog L;
  try {
    L = readMissionLog(missionLogFiles(run));
  } catch (const std::exception& e) {
    problem(std::string("no mission log: ") + e.what());
    return a;
  }
  a.reached_end = L.reached_end;
  a.contacts = L.contacts;
  a.sim_s = L.sim_s;
  a.announced = L.scans.size();
  if (!L.reached_end) problem("no END_OF_EXPERIMENT in the log; last state " + L.final_state);
  if (L.contacts) problem(std::to_string(L.contacts) + " contacts with the hall");
  std::set<std::string> distinct;
  for (const auto& s : L.scans) distinct.insert(s.path);
  if (distinct.size() < min_scans) problem(std::to_string(distinct.size()) + " scans, fewer than " + std::to_string(min_scans));
  std::set<std::string> paths;
  for (const auto& s : L.scans) {
    if (!paths.insert(s.path).second) {  // the same file again: its first SCAN_DONE was lost
      ++a.reannounced;
      continue;
    }
    if (!fs::exists(s.path)) {
      ++a.missing;
      problem("missing scan " + s.path);
      continue;
    }
    try {
      const auto scan = io::readScan(s.path);
      if (bridge::scanChecksum(scan) != scan.meta.at("checksum")) {
        ++a.bad_checksum;
        problem("bad checksum: " + s.path);
        continue;
      }
      if (scan.pose_kind != io::PoseKind::Estimated) {
        problem("the scan's pose is not the localization's: " + s.path);
        continue;
      }
      const auto truth = io::readScanTruth(io::truthPathOf(s.path));
      const double off = (scan.pose.translation() - truth.pose.translation()).norm();
      a.max_pose_error_m = std::max(a.max_pose_error_m, off);
      if (off >= max_pose_error_m) {
        ++a.pose_off;
        problem(s.path + ": the localization's pose is " + std::to_string(off) + " m from the truth");
      }
      ++a.valid;
    } catch (const std::exception& e) {
      ++a.bad_checksum;
      problem(s.path + ": " + e.what());
    }
  }
  std::size_t files = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(run + "/scans", ec)) {
    files += e.path().extension() == ".pcd";
    a.partial_files += e.path().filename().string().find(".tmp-") != std::string::npos;
  }
  if (files != paths.size()) problem(std::to_string(files) + " scan files for " + std::to_string(paths.size()) + " SCAN_DONE");
  if (a.partial_files) problem(std::to_string(a.partial_files) + " partial scan files left");
  const std::string journal = run + "/controller/controller.journal.json";
  if (!fs::exists(journal)) {
    problem("no controller journal");
    return a;
  }
  const auto j = Json::parse(io::readFile(journal));
  for (const auto& s : j.at("scans")) {
    ++a.journal_scans;
    const std::string note = s.at("note").get<std::string>();
    if ((note == "checkpoint" || note == "cannot go back") && recovery_scans_ok) {
      ++a.recovery_scans;
    } else if (note != "start" && note != "reached") {
      ++a.off_sp;
      problem("a scan where the robot stood: " + note);
    }
  }
  if (a.valid > a.journal_scans) {  // a scan taken twice (the journal counts each SP's once)
    a.duplicated = a.valid - a.journal_scans;
    problem(std::to_string(a.valid) + " valid scans for " + std::to_string(a.journal_scans) + " in the journal: " +
            std::to_string(a.duplicated) + " taken twice");
  }
  if (a.journal_scans > a.valid) problem(std::to_string(a.journal_scans) + " scans in the journal, " + std::to_string(a.valid) + " valid");
  return a;
}

}  // namespace ess::report
