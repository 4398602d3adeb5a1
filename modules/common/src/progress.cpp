#include "ess/common/progress.hpp"

#include <cstdio>
#include <unistd.h>

namespace ess {

ProgressBar::ProgressBar(std::string label) : label_(std::move(label)), tty_(isatty(2) != 0) {}

void ProgressBar::operator()(std::size_t done, std::size_t total) {
  if (total == 0) return;
  const int pct = static_cast<int>(100.0 * static_cast<double>(done) / static_cast<double>(total));
  if (pct == last_percent_) return;
  // Without a terminal, print every 10 % only, one line each.
  if (!tty_ && pct != 100 && pct / 10 == last_percent_ / 10 && last_percent_ >= 0) return;
  last_percent_ = pct;
  const int width = 30, filled = pct * width / 100;
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(width - filled), '.');
  std::fprintf(stderr, "%s%s [%s] %3d%% (%zu/%zu)%s", tty_ ? "\r" : "", label_.c_str(),
               bar.c_str(), pct, done, total, (tty_ && pct < 100) ? "" : "\n");
  std::fflush(stderr);
}

}  // namespace ess
