#include "ess/nodes/command_arbiter.hpp"

namespace ess::nodes {

bool CommandArbiter::accept(const std::string& source, std::int64_t now_us) {
  if (source == "teleop") {
    last_teleop_us_ = now_us;
    return true;
  }
  if (last_teleop_us_ >= 0 && now_us - last_teleop_us_ <= hold_us_) {
    ++overridden_;
    return false;
  }
  return true;
}

}  // namespace ess::nodes
