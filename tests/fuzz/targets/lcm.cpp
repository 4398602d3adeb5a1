// Fuzz target: every LCM decoder (bridge::decodeAs<T> over the lcm-gen code of each message of
// modules/msgs/lcm, then validate(), then fromLcm() where the bridge converts the type). The first
// byte picks the type (its value modulo the count, in the order of kTypes), the rest is the
// message as it arrives on the bus. Properties: decoding never throws or crashes; a message that
// decodes Ok encodes again (bridge::encode does not throw), and that encoding decodes Ok to the
// same bytes.
#include "../fuzz_util.hpp"
#include "ess/bridge/codec.hpp"
#include "ess/bridge/convert.hpp"

#include "../lcm_types.hpp"

#include <type_traits>

namespace {
using kTypes = ess::fuzz::LcmTypes;

// fromLcm() where the bridge has one (it may reject: the reason is returned, never thrown).
template <class T>
void convert(const T& m) {
  if constexpr (std::is_same_v<T, ess_msgs::pose_cov_t> || std::is_same_v<T, ess_msgs::wheel_odom_t> ||
                std::is_same_v<T, ess_msgs::velocity_cmd_t> || std::is_same_v<T, ess_msgs::lidar_scan_t> ||
                std::is_same_v<T, ess_msgs::image_t>) {
    const auto r = ess::bridge::fromLcm(m);
    if (!r && r.error.empty()) ess::fuzz::bug(std::string(T::getTypeName()) + ": fromLcm rejected without a reason");
  }
}

template <class T>
void decodeOne(const std::uint8_t* data, std::size_t size) {
  using namespace ess;
  T msg;
  std::string error;
  const bridge::Decoded d = bridge::decodeAs(data, size, msg, error);
  if (d != bridge::Decoded::Ok) {
    if (error.empty()) fuzz::bug(std::string(T::getTypeName()) + ": rejected without a reason");
    return;
  }
  convert(msg);
  std::vector<std::uint8_t> again;
  try {
    again = bridge::encode(msg);
  } catch (const std::exception& e) {
    fuzz::bug(std::string(T::getTypeName()) + ": a decoded message does not encode: " + e.what());
  }
  T back;
  if (bridge::decodeAs(again.data(), again.size(), back, error) != bridge::Decoded::Ok)
    fuzz::bug(std::string(T::getTypeName()) + ": its own encoding does not decode: " + error);
  if (bridge::encode(back) != again) fuzz::bug(std::string(T::getTypeName()) + ": encode(decode(encode(m))) != encode(m)");
}

template <std::size_t... I>
void dispatch(std::size_t which, const std::uint8_t* data, std::size_t size, std::index_sequence<I...>) {
  ((which == I ? decodeOne<std::tuple_element_t<I, kTypes>>(data, size) : void()), ...);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  constexpr std::size_t n = std::tuple_size_v<kTypes>;
  dispatch(data[0] % n, data + 1, size - 1, std::make_index_sequence<n>{});
  return 0;
}
