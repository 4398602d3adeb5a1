#include "ess/common/cli.hpp"

#include <tclap/CmdLine.h>

#include <cmath>
#include <memory>
#include <cstdlib>

namespace ess {

// TCLAP (the parser MRPT's own tools use) does the matching; this wrapper keeps the tools'
// conventions: --key=value as well as --key value, -h for --help, usage errors as UsageError.
Args::Args(int argc, char** argv, int first, const std::set<std::string>& flags,
           const std::set<std::string>& options) {
  std::vector<std::string> tokens{argc > 0 ? argv[0] : "ess"};
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h") a = "--help";
    if (a.rfind("--", 0) != 0 || a == "--") {
      tokens.push_back(a);
      continue;
    }
    std::string key = a.substr(2);
    const auto eq = key.find('=');
    const bool inline_value = eq != std::string::npos;
    std::string value = inline_value ? key.substr(eq + 1) : std::string();
    if (inline_value) key = key.substr(0, eq);
    if (flags.count(key)) {
      if (inline_value) throw UsageError("--" + key + " takes no value");
      tokens.push_back("--" + key);
    } else if (options.count(key)) {
      tokens.push_back("--" + key);
      if (inline_value) tokens.push_back(value);
      else if (i + 1 >= argc) throw UsageError("--" + key + " needs a value");
      else tokens.push_back(argv[++i]);
    } else {
      throw UsageError("unknown option --" + key);
    }
  }
  TCLAP::CmdLine cmd("", ' ', "", false);
  cmd.setExceptionHandling(false);
  std::vector<std::unique_ptr<TCLAP::SwitchArg>> switches;
  std::vector<std::unique_ptr<TCLAP::MultiArg<std::string>>> values;
  for (const auto& f : flags) {
    switches.push_back(std::make_unique<TCLAP::SwitchArg>("", f, f, false));
    cmd.add(*switches.back());
  }
  for (const auto& o : options) {
    values.push_back(std::make_unique<TCLAP::MultiArg<std::string>>("", o, o, false, "value"));
    cmd.add(*values.back());
  }
  TCLAP::UnlabeledMultiArg<std::string> rest("positional", "positional arguments", false, "arg");
  cmd.add(rest);
  try {
    cmd.parse(tokens);
  } catch (const TCLAP::ArgException& e) {
    throw UsageError(e.error() + (e.argId().empty() ? "" : " (" + e.argId() + ")"));
  }
  for (const auto& sw : switches)
    if (sw->getValue()) flags_.insert(sw->getName());
  for (const auto& v : values)
    if (!v->getValue().empty()) values_[v->getName()] = v->getValue().back();  // the last one given wins
  positional_ = rest.getValue();
}

std::string Args::get(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

double Args::number(const std::string& name, double fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || *end != '\0' || !std::isfinite(v))
    throw UsageError("--" + name + ": '" + it->second + "' is not a number");
  return v;
}

long long Args::integer(const std::string& name, long long fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  char* end = nullptr;
  const long long v = std::strtoll(it->second.c_str(), &end, 10);
  if (end == it->second.c_str() || *end != '\0')
    throw UsageError("--" + name + ": '" + it->second + "' is not an integer");
  return v;
}

}  // namespace ess

#include <filesystem>
#include <unistd.h>

namespace ess {
std::string defaultParamsPath(const std::string& name) {
  namespace fs = std::filesystem;
  const std::string local = "params/" + name;
  if (fs::is_regular_file(local)) return local;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path cand = exe.parent_path().parent_path().parent_path() / "params" / name;
    if (fs::is_regular_file(cand)) return cand.string();
  }
  return local;
}
}  // namespace ess
