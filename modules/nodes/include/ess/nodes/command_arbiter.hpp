#pragma once
// The base's choice of command source (issue #14): the operator's teleop over the autonomy; no
// command at all stops the base after its dead-man timeout (HuskySim).

#include <cstddef>
#include <cstdint>
#include <string>

namespace ess::nodes {

/// Which CMD_VEL the base obeys (issue #14): a "teleop" command always, any other only when no
/// teleop command came for teleop_priority_us (the operator overrides the autonomy).
class CommandArbiter {
 public:
  explicit CommandArbiter(std::int64_t teleop_priority_us) : hold_us_(teleop_priority_us) {}
  /// True when a command from `source` arriving at `now_us` is to be obeyed.
  bool accept(const std::string& source, std::int64_t now_us);
  std::size_t overridden() const { return overridden_; }

 private:
  std::int64_t hold_us_, last_teleop_us_ = -1;
  std::size_t overridden_ = 0;
};

}  // namespace ess::nodes
