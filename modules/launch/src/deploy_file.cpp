// The deploy file (INI) read into a Deployment: the only place the launcher reads its file.
#include "deployment_detail.hpp"

#include "ess/common/error.hpp"
#include "ess/io/ini.hpp"
#include "ess/msgs/channels.hpp"

#include <csignal>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <set>

namespace ess::launch {
namespace fs = std::filesystem;
using detail::expand;

namespace {

int signalByName(const std::string& n, const io::Ini& ini, const std::string& sec) {
  static const std::map<std::string, int> k = {{"SIGTERM", SIGTERM}, {"SIGINT", SIGINT}, {"SIGKILL", SIGKILL},
                                               {"SIGHUP", SIGHUP}, {"SIGQUIT", SIGQUIT}, {"SIGUSR1", SIGUSR1}};
  const auto it = k.find(n);
  if (it == k.end()) ini.fail(sec, "stop_signal", n, "one of SIGTERM, SIGINT, SIGKILL, SIGHUP, SIGQUIT, SIGUSR1");
  return it->second;
}

}  // namespace

Deployment readDeployment(const std::string& path, const std::map<std::string, std::string>& overrides,
                          const std::string& run_dir_override) {
  const io::Ini ini(path);
  Deployment d;
  d.source = fs::absolute(path).lexically_normal().string();
  d.name = ini.string("deploy", "name", fs::path(path).stem().string());
  std::map<std::string, std::string> vars;
  // $(root): the repository (the deployment file is <root>/params/deploy/x.ini by default).
  d.root = ini.string("deploy", "root", "");
  d.root = d.root.empty() ? fs::path(d.source).parent_path().parent_path().parent_path().string()
                          : fs::absolute(fs::path(d.source).parent_path() / d.root).lexically_normal().string();
  vars["root"] = d.root;
  vars["deploy_dir"] = fs::path(d.source).parent_path().string();
  for (const auto& k : ini.keys("vars")) vars[k] = ini.string("vars", k, "");
  for (const auto& [k, v] : overrides) vars[k] = v;
  vars["bin"] = vars.count("bin") ? vars["bin"] : d.root + "/build/bin";
  char ts[32];
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  std::strftime(ts, sizeof ts, "%Y%m%d-%H%M%S", &tm);
  d.run_dir = run_dir_override.empty() ? d.root + "/runs/" + d.name + "-" + ts : run_dir_override;
  d.run_dir = fs::absolute(d.run_dir).lexically_normal().string();
  vars["run_dir"] = d.run_dir;
  for (auto& [k, v] : vars) v = expand(v, vars, d.source + " [vars] " + k);
  // LCM_DEFAULT_URL wins (the environment says where the bus is), then the file, then the default.
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  d.lcm_url = (env_url && *env_url) ? std::string(env_url) : expand(ini.string("deploy", "lcm_url", msgs::kDefaultUrl), vars, d.source);
  d.logger = ini.boolean("deploy", "logger", true);
  d.logger_channels = ini.string("deploy", "logger_channels", ".*");
  const auto names = ini.list("deploy", "processes");
  if (names.empty()) ini.fail("deploy", "processes", "", "a list of process sections");
  std::set<std::string> seen;
  std::vector<ProcessSpec> specs;
  for (const auto& n : names) {
    if (!ini.hasSection(n)) ini.fail("deploy", "processes", n, "the name of a section of the file");
    if (!seen.insert(n).second) ini.fail("deploy", "processes", n, "listed once");
    if (!ini.boolean(n, "enabled", true)) continue;
    const std::string where = d.source + " [" + n + "]";
    ProcessSpec p;
    p.name = n;
    p.command = expand(ini.string(n, "command", ""), vars, where);
    if (p.command.empty()) ini.fail(n, "command", "", "an executable");
    if (p.command.find('/') != std::string::npos && fs::path(p.command).is_relative()) p.command = d.root + "/" + p.command;
    for (const auto& w : detail::splitWords(ini.string(n, "args", ""))) p.args.push_back(expand(w, vars, where));
    for (const auto& w : detail::splitWords(ini.string(n, "env", ""))) {
      const auto eq = w.find('=');
      if (eq == std::string::npos || eq == 0) ini.fail(n, "env", w, "KEY=VALUE words");
      p.env[w.substr(0, eq)] = expand(w.substr(eq + 1), vars, where);
    }
    p.depends = ini.list(n, "depends");
    p.respawn = ini.boolean(n, "respawn", p.respawn);
    p.respawn_delay_s = ini.number(n, "respawn_delay_s", p.respawn_delay_s);
    p.respawn_delay_max_s = ini.number(n, "respawn_delay_max_s", p.respawn_delay_max_s);
    p.max_restarts = static_cast<int>(ini.count(n, "max_restarts", static_cast<std::uint64_t>(p.max_restarts)));
    p.stable_s = ini.number(n, "stable_s", p.stable_s);
    p.stop_signal = signalByName(ini.string(n, "stop_signal", "SIGTERM"), ini, n);
    p.grace_s = ini.number(n, "grace_s", p.grace_s);
    p.heartbeat = ini.boolean(n, "heartbeat", p.heartbeat);
    p.heartbeat_timeout_s = ini.number(n, "heartbeat_timeout_s", p.heartbeat_timeout_s);
    p.startup_timeout_s = ini.number(n, "startup_timeout_s", p.startup_timeout_s);
    if (p.respawn_delay_s < 0 || p.grace_s < 0 || p.heartbeat_timeout_s <= 0 || p.startup_timeout_s <= 0)
      ini.fail(n, "respawn_delay_s/grace_s/heartbeat_timeout_s", "", "non-negative (timeouts positive)");
    specs.push_back(p);
  }
  // Dependencies first (stable topological order by the listed order); a cycle or an unknown
  // name is an error.
  std::string proc, dep;
  if (detail::unknownDependency(specs, proc, dep)) ini.fail(proc, "depends", dep, "an enabled process of this deployment");
  if (!detail::startOrder(specs, d.processes)) ini.fail("deploy", "processes", "", "free of dependency cycles");
  return d;
}

}  // namespace ess::launch
