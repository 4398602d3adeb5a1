#pragma once
// Safe encoding and decoding of any ess_msgs type: decode() never throws (a truncated buffer, a
// negative or absurd array length, a string with a NUL byte, a failed validation all give a
// reason); encode() validates
// first, so that a vector shorter than its length field is never read past its end.

#include "ess/bridge/validate.hpp"

#include <algorithm>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

namespace ess::bridge {

/// Whether `msg` encodes to exactly `n` bytes equal to `data` (a decoded message that does not
/// holds a string with a NUL byte inside it).
template <typename T>
bool encodesBackTo(const T& msg, const std::uint8_t* data, std::size_t n) {
  if (static_cast<std::size_t>(msg.getEncodedSize()) != n) return false;
  std::vector<std::uint8_t> buf(n);
  return msg.encode(buf.data(), 0, static_cast<int>(n)) == static_cast<int>(n) && std::equal(buf.begin(), buf.end(), data);
}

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
    // The message must be what encoding it gives back: LCM's decoder keeps a NUL byte inside a
    // string ("a\0b"), which its encoder and every C API cut at the NUL, so a name or path checked
    // here would not be the one used (found by fuzzing).
    if (!encodesBackTo(out, static_cast<const std::uint8_t*>(data), static_cast<std::size_t>(n))) {
      error = std::string(T::getTypeName()) + ": a string holds a NUL byte";
      return Decoded::Malformed;
    }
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
