#pragma once
// The processes read their parameter files with the project's INI reader.
#include "ess/io/ini.hpp"

namespace ess::nodes {
using Ini = io::Ini;
}  // namespace ess::nodes
