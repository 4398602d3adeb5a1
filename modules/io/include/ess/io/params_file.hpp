#pragma once
// Parameter files (params/*.ini): read with their @include lines resolved, applied to a schema
// of ess::params. Every tool reads its parameters through loadParams(): an unknown section or
// key, a duplicate key or a value out of its declared range is an error naming FILE:LINE.

#include "ess/common/params.hpp"

#include <string>

namespace ess::io {

/// Reads `path`; an `@include OTHER` line (OTHER relative to the including file) reads OTHER
/// first and lets this file override its entries. A missing file, an include cycle or a syntax
/// error is an ess::ParseError / ess::IoError naming the file and line.
params::Document readParamsFile(const std::string& path);

/// readParamsFile() + schema.apply() + rejection of every entry the schema does not declare.
/// Returns the document (for readers of sections whose keys are data).
params::Document loadParams(const std::string& path, const params::Schema& schema);

}  // namespace ess::io
