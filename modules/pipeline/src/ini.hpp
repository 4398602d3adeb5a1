#pragma once
// The pipeline jobs read params/*.ini with the project's INI reader.
#include "ess/io/ini.hpp"

namespace ess::pipeline::detail {
using Ini = io::Ini;
}  // namespace ess::pipeline::detail
