#pragma once
// JSON for summaries, manifests and benchmark files: nlohmann-json with ordered keys (the order a
// run wrote them in), as Debian ships it.

#include <nlohmann/json.hpp>

#include <string>

namespace ess {

using Json = nlohmann::ordered_json;

/// The member `key` of an object, or nullptr (also when `j` is not an object).
inline const Json* jsonFind(const Json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  const auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

/// A number member, or `fallback` when it is missing or not a number.
inline double jsonNumber(const Json& j, const std::string& key, double fallback = 0.0) {
  const Json* v = jsonFind(j, key);
  return v && v->is_number() ? v->get<double>() : fallback;
}

}  // namespace ess
