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
  /// Uniform integer in [0, n).
  std::size_t index(std::size_t n) { return static_cast<std::size_t>(uniform() * static_cast<double>(n)) % n; }
  /// Fisher-Yates shuffle.
  /// The generator's state as text (std::mt19937_64's own format), to save a mission.
  std::string state() const {
    std::ostringstream o;
    o << gen_;
    return o.str();
  }
  /// Restores a state() string; false (and the generator unchanged) when it is not one.
  bool setState(const std::string& s) {
    std::istringstream in(s);
    std::mt19937_64 g;
    if (!(in >> g)) return false;
    gen_ = g;
    return true;
  }
  template <typename T>
  void shuffle(std::vector<T>& v) {
    for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[index(i)]);
  }

 private:
  std::mt19937_64 gen_;
};

}  // namespace ess
