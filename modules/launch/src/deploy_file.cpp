// The deploy file (INI) read into a Deployment: the only place the launcher reads its file.
#include "deployment_detail.hpp"

#include "ess/common/error.hpp"
#include "ess/common/params.hpp"
#include "ess/io/params_file.hpp"
#include "ess/msgs/channels.hpp"

#include <csignal>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>
#include <set>

namespace ess::launch {
namespace fs = std::filesystem;
using detail::expand;

namespace {

// The deploy file declared once: [deploy], [vars] (names are data) and one section per process.
struct DeploySection {
  std::string name, root, lcm_url = msgs::kDefaultUrl, logger_channels = ".*";
  bool logger = true;
  std::vector<std::string> processes;
};

params::Schema deploySchema(DeploySection& d) {
  params::Schema s;
  s.section("deploy", "The deployment.");
  s.text("name", d.name, "the deployment's name (default: the file's stem); the run directory is runs/NAME-DATE");
  s.text("root", d.root, "the repository, relative to the file (default: three levels up, <root>/params/deploy/x.ini)");
  s.text("lcm_url", d.lcm_url, "LCM URL for every process (LCM_DEFAULT_URL when set wins)");
  s.boolean("logger", d.logger, "record the run with lcm-logger to $(run_dir)/lcm.log");
  s.text("logger_channels", d.logger_channels, "regular expression of the channels recorded");
  s.words("processes", d.processes, "the process sections, in start order (dependencies first)");
  return s;
}

struct ProcessSection {
  std::string command, args, env;
  bool enabled = true;
};

params::Schema processSchema(const std::string& name, ProcessSection& f, ProcessSpec& p) {
  params::Schema s;
  s.section(name);
  s.text("command", f.command, "the executable (absolute, or relative to $(root)); $(var) expanded");
  s.text("args", f.args, "its arguments (words; quotes group); $(var) expanded");
  s.text("env", f.env, "KEY=VALUE words added to the environment");
  s.words("depends", p.depends, "processes started (and ready) before this one");
  s.boolean("enabled", f.enabled, "false leaves the process out");
  s.boolean("respawn", p.respawn, "restart when it exits or dies");
  s.number("respawn_delay_s", p.respawn_delay_s, "s", params::nonNegative(), "first back-off; doubles per restart");
  s.number("respawn_delay_max_s", p.respawn_delay_max_s, "s", params::nonNegative(), "back-off cap");
  s.integer("max_restarts", p.max_restarts, "count", 0, 1000000,
            "restarts within restart_window_s; then it stays down (the deployment goes on)");
  s.boolean("required", p.required,
            "given up, it ends the deployment: everything is stopped and ess-launch exits 3 (the mission cannot go on without it)");
  s.number("restart_window_s", p.restart_window_s, "s", params::positive(),
           "a restart older than this no longer counts towards max_restarts");
  s.number("stable_s", p.stable_s, "s", params::nonNegative(), "running this long resets the back-off");
  s.choice("stop_signal", p.stop_signal,
           {{"SIGTERM", SIGTERM}, {"SIGINT", SIGINT}, {"SIGKILL", SIGKILL}, {"SIGHUP", SIGHUP}, {"SIGQUIT", SIGQUIT},
            {"SIGUSR1", SIGUSR1}},
           "the signal that stops it");
  s.number("grace_s", p.grace_s, "s", params::nonNegative(), "after the stop signal, then SIGKILL");
  s.boolean("heartbeat", p.heartbeat, "expects heartbeat_t from ESS_PROCESS_NAME");
  s.number("heartbeat_timeout_s", p.heartbeat_timeout_s, "s", params::positive(), "silent longer (after the first): restart");
  s.number("startup_timeout_s", p.startup_timeout_s, "s", params::positive(), "first heartbeat within this: else restart");
  s.boolean("ends_deployment", p.ends_deployment,
            "its own exit with status 0 ends the deployment: the others are stopped, ess-launch exits 0 (the mission "
            "controller at END OF EXPERIMENT)");
  return s;
}

}  // namespace

Deployment readDeployment(const std::string& path, const std::map<std::string, std::string>& overrides,
                          const std::string& run_dir_override, const std::string& fault_overrides) {
  const params::Document doc = io::readParamsFile(path);
  auto known = std::map<std::string, std::vector<std::string>>{};
  DeploySection ds;
  const params::Schema dschema = deploySchema(ds);
  dschema.apply(doc);
  known["deploy"] = dschema.known()["deploy"];
  Deployment d;
  d.source = fs::absolute(path).lexically_normal().string();
  d.name = ds.name.empty() ? fs::path(path).stem().string() : ds.name;
  std::map<std::string, std::string> vars;
  // $(root): the repository (the deployment file is <root>/params/deploy/x.ini by default).
  d.root = ds.root.empty() ? fs::path(d.source).parent_path().parent_path().parent_path().string()
                           : fs::absolute(fs::path(d.source).parent_path() / ds.root).lexically_normal().string();
  vars["root"] = d.root;
  vars["deploy_dir"] = fs::path(d.source).parent_path().string();
  for (const auto& k : doc.keys("vars")) vars[k] = doc.find("vars", k)->value;
  known["vars"] = doc.keys("vars");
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
  d.lcm_url = (env_url && *env_url) ? std::string(env_url) : expand(ds.lcm_url, vars, d.source);
  d.logger = ds.logger;
  d.logger_channels = ds.logger_channels;
  if (ds.processes.empty()) doc.fail("deploy", "[deploy] processes must list the process sections");
  std::set<std::string> seen;
  std::vector<ProcessSpec> specs;
  for (const auto& n : ds.processes) {
    if (n == "deploy" || n == "vars" || !doc.hasSection(n))
      doc.fail("deploy", "[deploy] processes: '" + n + "' is not the name of a process section of the file");
    if (!seen.insert(n).second) doc.fail("deploy", "[deploy] processes: '" + n + "' is listed twice");
    ProcessSection f;
    ProcessSpec p;
    p.name = n;
    const params::Schema ps = processSchema(n, f, p);
    ps.apply(doc);
    known[n] = ps.known()[n];
    if (!f.enabled) continue;
    const std::string where = d.source + " [" + n + "]";
    p.command = expand(f.command, vars, where);
    if (p.command.empty()) doc.fail(n, "[" + n + "] command: an executable is needed");
    if (p.command.find('/') != std::string::npos && fs::path(p.command).is_relative()) p.command = d.root + "/" + p.command;
    for (const auto& w : detail::splitWords(f.args)) p.args.push_back(expand(w, vars, where));
    for (const auto& w : detail::splitWords(f.env)) {
      const auto eq = w.find('=');
      if (eq == std::string::npos || eq == 0) doc.fail(n, "[" + n + "] env: '" + w + "' is not KEY=VALUE");
      p.env[w.substr(0, eq)] = expand(w.substr(eq + 1), vars, where);
    }
    specs.push_back(p);
  }
  // [faults], then --fault over it (its own "file" in errors).
  {
    params::Schema fs_;
    nodes::declare(fs_, d.faults);
    fs_.apply(doc);
    known["faults"] = fs_.known()["faults"];
    if (!fault_overrides.empty()) {
      std::string text = "[faults]\n";
      for (const auto& [k, v] : parseVarOverrides(fault_overrides)) text += k + " = " + v + "\n";
      const auto odoc = params::Document::parse(text, "--fault");
      fs_.apply(odoc);
      odoc.rejectUnused(fs_.known());
    }
  }
  doc.rejectUnused(known);
  // Dependencies first (stable topological order by the listed order); a cycle or an unknown
  // name is an error.
  std::string proc, dep;
  if (detail::unknownDependency(specs, proc, dep))
    doc.fail(proc, "[" + proc + "] depends: '" + dep + "' is not an enabled process of this deployment");
  if (!detail::startOrder(specs, d.processes)) doc.fail("deploy", "[deploy] processes must be free of dependency cycles");
  return d;
}

std::string printDeployFile(const std::string& path) {
  const params::Document doc = io::readParamsFile(path);
  DeploySection ds;
  params::Schema all = deploySchema(ds);
  all.apply(doc);
  std::string vars = "\n[vars]\n# words, $(name) in command/args/env: the deployment's variables (also $(root), $(bin),\n"
                     "# $(run_dir), $(deploy_dir))\n";
  for (const auto& k : doc.keys("vars")) vars += k + " = " + doc.find("vars", k)->value + "\n";
  std::vector<std::unique_ptr<ProcessSection>> fs;
  std::vector<std::unique_ptr<ProcessSpec>> ps;
  for (const auto& n : ds.processes) {
    fs.push_back(std::make_unique<ProcessSection>());
    ps.push_back(std::make_unique<ProcessSpec>());
    all.add(processSchema(n, *fs.back(), *ps.back()));
  }
  nodes::FaultConfig faults;
  nodes::declare(all, faults);
  all.apply(doc);
  const std::string text = all.print();
  const auto split = text.find("\n[", text.find("[deploy]") + 1);
  return split == std::string::npos ? text + vars : text.substr(0, split) + vars + text.substr(split);
}

}  // namespace ess::launch
