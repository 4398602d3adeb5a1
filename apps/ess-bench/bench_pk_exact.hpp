#pragma once
#include "ess/common/json.hpp"

#include <string>

namespace ess::bench {
/// The PK phase on the default factory with the exact voxel-to-SP visibility (Sec. 3.3.3, the
/// fast pk::ExactVisibility on all cores) for every candidate: pk_factory_exact.seconds (target
/// 60); on a sample of candidates the reference implementation (pk::visibility3DReverse on the
/// dense caster, one core) is timed in the same run and its visible sets compared bit for bit
/// (pk_factory_exact.visible_sets_equal), beside the fast one's time per candidate on one core.
Json benchPkFactoryExact(const std::string& source_dir);
}  // namespace ess::bench
