#pragma once
// The deployment model's pure parts, shared by the deploy-file reader and the tests of the module.

#include "ess/launch/deployment.hpp"

#include <string>
#include <vector>

namespace ess::launch::detail {

/// Words separated by white space; '...' or "..." keep spaces; no other shell syntax.
std::vector<std::string> splitWords(const std::string& s);

/// `s` with every $(name) replaced by vars[name]; throws ess::ParseError (naming `where`) for an
/// unknown variable or an unterminated $(.
std::string expand(const std::string& s, const std::map<std::string, std::string>& vars, const std::string& where);

/// A dependency that is not one of `specs` (process, dependency), if any.
bool unknownDependency(const std::vector<ProcessSpec>& specs, std::string& process, std::string& dependency);

/// `specs` with dependencies first (stable: by the listed order); false on a cycle.
bool startOrder(const std::vector<ProcessSpec>& specs, std::vector<ProcessSpec>& ordered);

}  // namespace ess::launch::detail
