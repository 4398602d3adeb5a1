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

/// A config `T` (anything with a `declare(params::Schema&, T&)`) read from `path`: its defaults,
/// then the file's values, every key checked.
template <class T>
T readParams(const std::string& path) {
  T value;
  params::Schema s;
  declare(s, value);
  loadParams(path, s);
  return value;
}

/// The effective parameters of a config `T` (anything with a `declare(params::Schema&, T&)`)
/// read from `path`, as an INI file with every key's unit, default, range and meaning: what
/// every tool's --print-params writes, and the format of params/*.ini.
template <class T>
std::string printParams(const std::string& path) {
  T value;
  params::Schema s;
  declare(s, value);
  loadParams(path, s);
  return s.print();
}

}  // namespace ess::io
