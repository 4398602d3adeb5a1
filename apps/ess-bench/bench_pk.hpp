#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// The PK phase on the default factory with params/ess.ini (3D visibility for every candidate,
/// 1 m step): runtime and peak memory.
Json benchPkFactory(const std::string& source_dir);
/// The same PK run with OctoMap's castRay as the ray caster (slow).
Json benchPkFactoryOctomap(const std::string& source_dir);
}  // namespace ess::bench
