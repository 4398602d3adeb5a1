#pragma once
// Progress of long work, reported by callback so that cores stay free of printing.

#include <cstddef>
#include <functional>
#include <string>

namespace ess {

/// Called with (done, total) as work advances; may be empty.
using ProgressFn = std::function<void(std::size_t done, std::size_t total)>;

/// A text progress bar on stderr for apps: "label [#####.....] 45% (450/1000)".
/// Redraws at most every 1 % and ends the line at 100 %. Prints plain lines when stderr is not a
/// terminal (no carriage returns in log files).
class ProgressBar {
 public:
  explicit ProgressBar(std::string label);
  void operator()(std::size_t done, std::size_t total);
  ProgressFn fn() { return [this](std::size_t d, std::size_t t) { (*this)(d, t); }; }

 private:
  std::string label_;
  int last_percent_ = -1;
  bool tty_;
};

}  // namespace ess
