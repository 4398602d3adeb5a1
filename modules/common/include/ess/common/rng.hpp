#pragma once
// Seeded random draws that give the same numbers on every platform (the standard distributions
// are implementation-defined).

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace ess {

/// The 64-bit Mersenne Twister, the same numbers and the same state text as std::mt19937_64
/// (libstdc++: the 312 words, then the position), with its twist vectorised where the CPU has
/// AVX2 or AVX-512 (integer operations: the same words on every CPU).
class Mt19937_64 {
 public:
  static constexpr std::size_t kN = 312, kM = 156;
  explicit Mt19937_64(std::uint64_t seed) {
    x_[0] = seed;
    for (std::size_t i = 1; i < kN; ++i) x_[i] = 6364136223846793005ULL * (x_[i - 1] ^ (x_[i - 1] >> 62)) + i;
    p_ = kN;
  }
  std::uint64_t operator()() {
    if (p_ >= kN) twist();
    std::uint64_t z = x_[p_++];
    z ^= (z >> 29) & 0x5555555555555555ULL;
    z ^= (z << 17) & 0x71D67FFFEDA60000ULL;
    z ^= (z << 37) & 0xFFF7EEE000000000ULL;
    return z ^ (z >> 43);
  }
  /// std::mt19937_64's operator<< text: the words, space-separated, then the position.
  std::string state() const;
  /// Reads a state() text; false (and the engine unchanged) when it is not one.
  bool setState(const std::string& s);

 private:
  void twist();
  std::uint64_t x_[kN];
  std::size_t p_;
};

namespace detail {
/// The 256 layers of the normal ziggurat (Marsaglia and Tsang 2000, with Doornik's 2005 signed
/// draw): x[0] the base strip's width v / f(r), x[1] = r, ... x[256] = 0, and f[i] = exp(-x[i]^2 / 2).
struct ZigguratTables {
  double x[257];
  double f[257];
};
const ZigguratTables& zigguratTables();
/// A draw x of layer `layer` that left Rng::normalZiggurat's fast path (about 1.2 %): for the base
/// strip (layer 0) replaces x by a draw from the tail beyond r, for the other layers accepts x when
/// it lies under the curve in the layer's wedge; false: draw again.
bool zigguratAccept(Mt19937_64& gen, std::size_t layer, double& x);
}  // namespace detail

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(gen_() >> 11) * (1.0 / 9007199254740992.0); }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Standard normal (Box-Muller).
  double normal() {
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * uniform());
  }
  /// Standard normal by the ziggurat: one 64-bit draw and a table look-up on 98.8 % of the draws
  /// (about 3 ns against 25 ns for normal(), whose glibc log and cos are most of it). Another
  /// sequence than normal()'s; the scan simulator draws hundreds of millions of them a mission.
  /// The low 8 bits pick the layer, the top 53 a signed uniform in [-1, 1): independent bits.
  double normalZiggurat() {
    static const detail::ZigguratTables& t = detail::zigguratTables();
    for (;;) {
      const std::uint64_t b = gen_();
      const std::size_t i = b & 0xFF;
      double x = static_cast<double>(static_cast<std::int64_t>(b) >> 11) * (1.0 / 4503599627370496.0) * t.x[i];
      if (std::abs(x) < t.x[i + 1] || detail::zigguratAccept(gen_, i, x)) return x;
    }
  }
  /// Uniform integer in [0, n).
  std::size_t index(std::size_t n) { return static_cast<std::size_t>(uniform() * static_cast<double>(n)) % n; }
  /// The generator's state as text (std::mt19937_64's own format), to save a mission.
  std::string state() const { return gen_.state(); }
  /// Restores a state() string; false (and the generator unchanged) when it is not one.
  bool setState(const std::string& s) { return gen_.setState(s); }
  /// Fisher-Yates shuffle.
  template <typename T>
  void shuffle(std::vector<T>& v) {
    for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[index(i)]);
  }

 private:
  Mt19937_64 gen_;
};

}  // namespace ess
