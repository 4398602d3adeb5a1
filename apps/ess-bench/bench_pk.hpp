#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// The PK phase on the default factory with params/ess.ini (3D visibility for every candidate,
/// 1 m step): runtime and peak memory.
Json benchPkFactory(const std::string& source_dir);
/// The same PK run with OctoMap's castRay as the ray caster (slow).
Json benchPkFactoryOctomap(const std::string& source_dir);
/// One NBS decision (candidate sampling + gain over all candidates) on the factory after the 15 PK
/// scans of an offline mission (params/ess.ini, the 'nine' disturbed factory as the truth).
Json benchNbsStep(const std::string& source_dir, const std::string& scratch_dir);
}  // namespace ess::bench
