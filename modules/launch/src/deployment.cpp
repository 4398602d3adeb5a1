#include "deployment_detail.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"

#include "ess/io/fs.hpp"
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>

namespace ess::launch {
namespace detail {

std::vector<std::string> splitWords(const std::string& s) {
  std::vector<std::string> out;
  std::string w;
  bool in = false;
  char q = 0;
  for (char c : s) {
    if (q) {
      if (c == q) q = 0; else w += c;
    } else if (c == '\'' || c == '"') {
      q = c;
      in = true;
    } else if (c == ' ' || c == '\t') {
      if (in) out.push_back(w);
      w.clear();
      in = false;
    } else {
      w += c;
      in = true;
    }
  }
  if (in) out.push_back(w);
  return out;
}

std::string expand(const std::string& s, const std::map<std::string, std::string>& vars, const std::string& where) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '$' && i + 1 < s.size() && s[i + 1] == '(') {
      const auto e = s.find(')', i);
      if (e == std::string::npos) throw ParseError(where, 0, "unterminated $( in '" + s + "'");
      const std::string k = s.substr(i + 2, e - i - 2);
      const auto it = vars.find(k);
      if (it == vars.end()) throw ParseError(where, 0, "unknown variable $(" + k + ") in '" + s + "'");
      out += it->second;
      i = e;
    } else {
      out += s[i];
    }
  }
  return out;
}

bool unknownDependency(const std::vector<ProcessSpec>& specs, std::string& process, std::string& dependency) {
  std::set<std::string> enabled;
  for (const auto& p : specs) enabled.insert(p.name);
  for (const auto& p : specs)
    for (const auto& dep : p.depends)
      if (!enabled.count(dep)) {
        process = p.name;
        dependency = dep;
        return true;
      }
  return false;
}

bool startOrder(const std::vector<ProcessSpec>& specs, std::vector<ProcessSpec>& ordered) {
  ordered.clear();
  std::set<std::string> placed;
  while (ordered.size() < specs.size()) {
    bool progress = false;
    for (const auto& p : specs) {
      if (placed.count(p.name)) continue;
      if (std::all_of(p.depends.begin(), p.depends.end(), [&](const std::string& x) { return placed.count(x) != 0; })) {
        ordered.push_back(p);
        placed.insert(p.name);
        progress = true;
      }
    }
    if (!progress) return false;
  }
  return true;
}

}  // namespace detail

std::map<std::string, std::string> parseVarOverrides(const std::string& sets) {
  std::map<std::string, std::string> vars;
  for (std::size_t i = 0; !sets.empty() && i <= sets.size();) {
    const auto comma = sets.find(',', i);
    const std::string kv = sets.substr(i, comma == std::string::npos ? std::string::npos : comma - i);
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--set expects NAME=VALUE, got '" + kv + "'");
    vars[kv.substr(0, eq)] = kv.substr(eq + 1);
    if (comma == std::string::npos) break;
    i = comma + 1;
  }
  return vars;
}

void describe(const Deployment& d, std::ostream& out) {
  out << "deployment " << d.name << "\nrun_dir " << d.run_dir << "\nlcm_url " << d.lcm_url << "\nlogger "
      << (d.logger ? "on" : "off") << "\n";
  for (const auto& p : d.processes) {
    out << p.name << ": " << p.command;
    for (const auto& x : p.args) out << " " << x;
    for (const auto& [k, v] : p.env) out << " [" << k << "=" << v << "]";
    if (!p.depends.empty()) {
      out << " (after";
      for (const auto& x : p.depends) out << " " << x;
      out << ")";
    }
    out << "\n";
  }
  if (d.faults.any()) out << "fault injection on:\n" << nodes::formatFaults(d.faults);
}

std::string newLaunchId() {
  std::random_device rd;
  const std::uint64_t v = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

std::string resumeLaunchId(const std::string& run_dir) {
  const std::string f = run_dir + "/launch.id";
  if (run_dir.empty() || !std::filesystem::exists(f))
    throw UsageError("--resume needs --run-dir DIR of an earlier ess-launch (" + (run_dir.empty() ? std::string("none given") : f + " does not exist") + ")");
  std::string id = io::readFile(f);
  while (!id.empty() && std::isspace(static_cast<unsigned char>(id.back()))) id.pop_back();
  if (id.size() != 16 || id.find_first_not_of("0123456789abcdef") != std::string::npos)
    throw UsageError(f + ": not a launch id ('" + id.substr(0, 40) + "')");
  return id;
}

}  // namespace ess::launch
