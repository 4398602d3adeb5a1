#include "ess/common/rng.hpp"

#include <algorithm>
#include <sstream>

namespace ess {

namespace {

constexpr std::uint64_t kUpper = ~0ULL << 31, kLower = ~kUpper, kA = 0xB5026F5AA96619E9ULL;

inline std::uint64_t mix(std::uint64_t a, std::uint64_t b, std::uint64_t far) {
  const std::uint64_t y = (a & kUpper) | (b & kLower);
  return far ^ (y >> 1) ^ ((0 - (y & 1)) & kA);
}

// libstdc++'s _M_gen_rand, in loops without a carried dependency (the first reads words not yet
// rewritten, the second words the first has rewritten), so that the compiler vectorises them.
__attribute__((target_clones("avx512f", "avx2", "default")))
void twistWords(std::uint64_t* x) {
  constexpr std::size_t n = Mt19937_64::kN, m = Mt19937_64::kM;
  for (std::size_t k = 0; k < n - m; ++k) x[k] = mix(x[k], x[k + 1], x[k + m]);
  for (std::size_t k = n - m; k < n - 1; ++k) x[k] = mix(x[k], x[k + 1], x[k + m - n]);
  x[n - 1] = mix(x[n - 1], x[0], x[m - 1]);
}

}  // namespace

void Mt19937_64::twist() {
  twistWords(x_);
  p_ = 0;
}

std::string Mt19937_64::state() const {
  std::ostringstream o;
  for (std::size_t i = 0; i < kN; ++i) o << x_[i] << ' ';
  o << p_;
  return o.str();
}

bool Mt19937_64::setState(const std::string& s) {
  std::istringstream in(s);
  std::uint64_t x[kN];
  std::size_t p = 0;
  for (std::size_t i = 0; i < kN; ++i)
    if (!(in >> x[i])) return false;
  if (!(in >> p) || p > kN) return false;
  std::copy(x, x + kN, x_);
  p_ = p;
  return true;
}

}  // namespace ess
