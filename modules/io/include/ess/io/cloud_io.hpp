#pragma once
// Point clouds with a per-point label: PCD (binary, PCL-readable) and PLY (binary).

#include "ess/world/sampling.hpp"

#include <string>

namespace ess::io {

/// PCD v0.7, fields x y z (float) and label (int32), DATA binary.
void writePcd(const std::string& path, const world::LabeledCloud& cloud);
/// Binary little-endian PLY, vertex properties x y z (float) and object_id (int).
void writeCloudPly(const std::string& path, const world::LabeledCloud& cloud);
/// Reads PCD (ascii or binary, fields x y z [label]) or PLY (ascii or binary little endian, x y z
/// [object_id|label]). Missing labels read as -1. Throws ess::ParseError / ess::IoError.
world::LabeledCloud readCloud(const std::string& path);

}  // namespace ess::io
