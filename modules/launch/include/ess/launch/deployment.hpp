#pragma once
// The deployment model of ess-launch: the processes a deployment file (params/deploy/*.ini,
// docs/deploy.md) names, resolved ($(vars) expanded, paths made absolute) and in start order.

#include "ess/nodes/faults.hpp"

#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <vector>

namespace ess::launch {

struct ProcessSpec {
  std::string name;                          ///< section name, also ESS_PROCESS_NAME
  std::string command;                       ///< executable (absolute, or relative to the root)
  std::vector<std::string> args;
  std::map<std::string, std::string> env;    ///< added to the launcher's environment
  std::vector<std::string> depends;          ///< started (and ready) before this one
  bool respawn = true;                       ///< restart when it exits or dies
  double respawn_delay_s = 1.0;              ///< first back-off; doubles per restart
  double respawn_delay_max_s = 30.0;         ///< back-off cap
  int max_restarts = 5;                      ///< within restart_window_s: then it stays down (the deployment goes on)
  double restart_window_s = 300.0;           ///< a restart older than this no longer counts
  double stable_s = 60.0;                    ///< running this long resets the back-off
  int stop_signal = 15;                      ///< SIGTERM
  double grace_s = 5.0;                      ///< after the stop signal, then SIGKILL
  bool heartbeat = true;                     ///< expects heartbeat_t from ESS_PROCESS_NAME
  double heartbeat_timeout_s = 5.0;          ///< silent longer (after the first): restart
  double startup_timeout_s = 30.0;           ///< first heartbeat within this: else restart
  /// Its own exit with status 0 (not a stop the launcher asked for) ends the deployment: every
  /// other process is stopped and ess-launch exits 0 (the mission controller at END OF EXPERIMENT).
  bool ends_deployment = false;
  /// Given up (max_restarts), it ends the deployment: every process is stopped and ess-launch
  /// exits kGaveUp, naming it (a lockstep participant: the simulation clock waits for it forever).
  bool required = false;
};

struct Deployment {
  std::string name;
  std::string source;                        ///< the file
  std::string root;                          ///< $(root): paths relative to it
  std::string run_dir;
  std::string lcm_url;
  bool logger = true;
  std::string logger_channels = ".*";
  std::vector<ProcessSpec> processes;        ///< in start order (dependencies first)
  nodes::FaultConfig faults;                 ///< [faults] (and --fault): none unless asked
  /// The launch's id (ESS_LAUNCH_ID of every child, RUN_DIR/launch.id): ess-husky's and
  /// ess-slam's state files resume only under it. A `--resume` launch reuses the run's id.
  std::string launch_id;
};

/// A new random launch id (16 hex digits).
std::string newLaunchId();
/// The launch id of the run directory `run_dir` to resume (its launch.id). ess::UsageError when
/// it has none (not a run of ess-launch).
std::string resumeLaunchId(const std::string& run_dir);

/// The deployment file's effective values (every key with its unit, default, meaning): what
/// `ess-launch --print-params` writes.
std::string printDeployFile(const std::string& path);

/// Reads a deployment file; `vars` adds or overrides [vars] ($(name) in command/args/env).
/// Throws ess::ParseError naming the file, section and key.
/// `faults` ("KEY=VALUE,...", ess-launch --fault) overrides the file's [faults] keys.
Deployment readDeployment(const std::string& path, const std::map<std::string, std::string>& vars,
                          const std::string& run_dir_override, const std::string& faults = "");

/// "A=1,B=2" (the --set option) as variables. Throws ess::UsageError on a word without NAME=.
std::map<std::string, std::string> parseVarOverrides(const std::string& sets);

/// The resolved deployment as ess-launch --dry-run prints it.
void describe(const Deployment& d, std::ostream& out);

}  // namespace ess::launch
