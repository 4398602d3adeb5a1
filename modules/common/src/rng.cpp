#include "ess/common/rng.hpp"

#include <algorithm>
#include <cmath>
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

namespace detail {

namespace {
// The ziggurat's r for 256 layers (Marsaglia and Tsang 2000); the common area v of the layers
// follows from it (f unnormalised: exp(-x^2 / 2)).
constexpr double kZigR = 3.6541528853610088;

ZigguratTables makeZigguratTables() {
  ZigguratTables t{};
  const auto f = [](double x) { return std::exp(-0.5 * x * x); };
  const double v = kZigR * f(kZigR) + std::sqrt(M_PI / 2.0) * std::erfc(kZigR / std::sqrt(2.0));
  t.x[0] = v / f(kZigR);
  t.x[1] = kZigR;
  for (int i = 1; i < 255; ++i) t.x[i + 1] = std::sqrt(-2.0 * std::log(v / t.x[i] + f(t.x[i])));
  t.x[256] = 0.0;
  for (int i = 0; i < 257; ++i) t.f[i] = f(t.x[i]);
  t.f[0] = 0.0;  // the base strip runs from the axis
  return t;
}

// Uniform in (0, 1), for the logarithms of the tail.
double uniformOpen(Mt19937_64& g) { return (static_cast<double>(g() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
}  // namespace

const ZigguratTables& zigguratTables() {
  static const ZigguratTables t = makeZigguratTables();
  return t;
}

bool zigguratAccept(Mt19937_64& gen, std::size_t layer, double& x) {
  if (layer == 0) {
    // The tail beyond r (Marsaglia 1964): exact, by rejection.
    double a, b;
    do {
      a = -std::log(uniformOpen(gen)) / kZigR;
      b = -std::log(uniformOpen(gen));
    } while (b + b < a * a);
    x = x < 0 ? -(kZigR + a) : kZigR + a;
    return true;
  }
  // The wedge between the layer's rectangle and the curve: under the curve, or draw again.
  const ZigguratTables& t = zigguratTables();
  const double y = t.f[layer] + (static_cast<double>(gen() >> 11) * (1.0 / 9007199254740992.0)) * (t.f[layer + 1] - t.f[layer]);
  return y < std::exp(-0.5 * x * x);
}

}  // namespace detail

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
