#pragma once
// Safe encoding and decoding of any ess_msgs type: decode() never throws (a truncated buffer, a
// negative or absurd array length, a failed validation all give a reason); encode() validates
// first, so that a vector shorter than its length field is never read past its end.

#include "ess/bridge/validate.hpp"

#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

namespace ess::bridge {

/// How a buffer decoded. Invalid: LCM decoded it but validate() rejected it; `out` holds the
/// message then (a reply can name the request it refuses).
enum class Decoded { Ok, Invalid, Malformed };

template <typename T>
Decoded decodeAs(const void* data, std::size_t size, T& out, std::string& error) {
  if (data == nullptr || size < 8) { error = std::string(T::getTypeName()) + ": message too short"; return Decoded::Malformed; }
  if (size > static_cast<std::size_t>(INT32_MAX)) { error = std::string(T::getTypeName()) + ": message too long"; return Decoded::Malformed; }
  error = precheck(static_cast<const T*>(nullptr), data, size);
  if (!error.empty()) return Decoded::Malformed;
  try {
    const int n = out.decode(data, 0, static_cast<int>(size));
    if (n < 0) { error = std::string(T::getTypeName()) + ": cannot decode (truncated or a wrong type hash)"; return Decoded::Malformed; }
  } catch (const std::bad_alloc&) {
    error = std::string(T::getTypeName()) + ": an array length beyond memory";
    return Decoded::Malformed;
  } catch (const std::exception& e) {
    error = std::string(T::getTypeName()) + ": cannot decode (" + e.what() + ")";
    return Decoded::Malformed;
  }
  error = validate(out);
  return error.empty() ? Decoded::Ok : Decoded::Invalid;
}

template <typename T>
bool decode(const void* data, std::size_t size, T& out, std::string& error) {
  return decodeAs(data, size, out, error) == Decoded::Ok;
}

template <typename T>
std::vector<std::uint8_t> encode(const T& msg) {
  const std::string why = validate(msg);
  if (!why.empty()) throw std::invalid_argument(why);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(msg.getEncodedSize()));
  if (msg.encode(buf.data(), 0, static_cast<int>(buf.size())) < 0)
    throw std::invalid_argument(std::string(T::getTypeName()) + ": encode failed");
  return buf;
}

}  // namespace ess::bridge
