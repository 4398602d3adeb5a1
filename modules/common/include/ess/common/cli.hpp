#pragma once
// A small command-line parser for the ess-* tools: positionals, --key value, --key=value, flags.

#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace ess {

/// A usage error: the tool prints it with its usage and exits with status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Args {
 public:
  /// `flags`: options without a value; `options`: options taking a value. Throws UsageError for
  /// anything else starting with "--".
  Args(int argc, char** argv, int first, const std::set<std::string>& flags,
       const std::set<std::string>& options);

  bool flag(const std::string& name) const { return flags_.count(name) != 0; }
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  std::string get(const std::string& name, const std::string& fallback) const;
  double number(const std::string& name, double fallback) const;
  long long integer(const std::string& name, long long fallback) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::set<std::string> flags_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

}  // namespace ess

namespace ess {
/// The default parameter file `name` (e.g. "ess.ini"): params/<name> under the current directory
/// when it exists there, else under the repository the executable was built in (<bin>/../../params,
/// as build/bin/ess-*), else the relative path (whose absence the caller reports).
std::string defaultParamsPath(const std::string& name);
}  // namespace ess
