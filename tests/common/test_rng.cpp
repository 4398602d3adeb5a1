// The project's Mersenne Twister against the standard library's: the same numbers and the same
// state text (saved missions hold that text), whichever twist the CPU runs.
#include "ess/common/rng.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

namespace {

std::string stdState(const std::mt19937_64& g) {
  std::ostringstream o;
  o << g;
  return o.str();
}

}  // namespace

TEST(Rng, Mt19937_64GivesTheStandardNumbersAndStateText) {
  for (const std::uint64_t seed : {0ULL, 1ULL, 5489ULL, 20240601ULL, 0xFFFFFFFFFFFFFFFFULL, 1000003ULL * 7 + 1000000ULL}) {
    std::mt19937_64 want(seed);
    ess::Mt19937_64 got(seed);
    ASSERT_EQ(stdState(want), got.state()) << "seed " << seed;
    for (int i = 0; i < 5000; ++i) {  // 16 twists
      ASSERT_EQ(want(), got()) << "seed " << seed << " draw " << i;
      if (i % 997 == 0) {
        ASSERT_EQ(stdState(want), got.state()) << "seed " << seed << " draw " << i;
      }
    }
  }
}

TEST(Rng, StateRoundTripsAndReadsTheStandardText) {
  std::mt19937_64 std_gen(42);
  for (int i = 0; i < 400; ++i) std_gen();
  ess::Rng a(7);
  ASSERT_TRUE(a.setState(stdState(std_gen)));  // a state saved by the standard engine
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(static_cast<double>(std_gen() >> 11) * (1.0 / 9007199254740992.0), a.uniform());
  const std::string saved = a.state();
  std::vector<double> next;
  for (int i = 0; i < 700; ++i) next.push_back(a.normal());
  ess::Rng b(1);
  ASSERT_TRUE(b.setState(saved));
  for (int i = 0; i < 700; ++i) ASSERT_EQ(next[i], b.normal());
  // Not a state: unchanged.
  const std::string before = b.state();
  EXPECT_FALSE(b.setState("1 2 3"));
  EXPECT_FALSE(b.setState("not a state"));
  EXPECT_FALSE(b.setState(saved.substr(0, saved.rfind(' ')) + " 313"));
  EXPECT_EQ(before, b.state());
}

// The ziggurat's draws follow the standard normal: the frequencies of 40 bins of width 0.25 over
// [-5, 5] (and the two tails beyond) against the normal's (chi-square), the moments, and the tail
// beyond r = 3.654 (layer 0's own sampler) and the wedges (the top layer has no fast path).
TEST(Rng, ZigguratDrawsTheStandardNormal) {
  constexpr int kN = 4000000, kBins = 40;
  for (const std::uint64_t seed : {1ULL, 77ULL}) {
    ess::Rng r(seed);
    std::vector<long> count(kBins + 2, 0);
    double m1 = 0, m2 = 0, m4 = 0;
    long beyond_r = 0;
    for (int i = 0; i < kN; ++i) {
      const double x = r.normalZiggurat();
      ASSERT_TRUE(std::isfinite(x));
      m1 += x;
      m2 += x * x;
      m4 += x * x * x * x;
      if (std::abs(x) > 3.6541528853610088) ++beyond_r;
      const int b = x < -5.0 ? 0 : x >= 5.0 ? kBins + 1 : 1 + std::min(kBins - 1, static_cast<int>((x + 5.0) / 0.25));
      ++count[b];
    }
    const auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    double chi2 = 0;
    int dof = -1;
    for (int b = 0; b < kBins + 2; ++b) {
      const double lo = b == 0 ? -INFINITY : -5.0 + 0.25 * (b - 1), hi = b == kBins + 1 ? INFINITY : -5.0 + 0.25 * b;
      const double want = kN * ((std::isinf(hi) ? 1.0 : cdf(hi)) - (std::isinf(lo) ? 0.0 : cdf(lo)));
      if (want < 20) continue;  // the far tails: counted in the moments
      chi2 += (count[b] - want) * (count[b] - want) / want;
      ++dof;
    }
    // 37 degrees of freedom: the 0.999 quantile is 69.3.
    EXPECT_LT(chi2, 69.3) << "seed " << seed << ", " << dof << " degrees of freedom";
    EXPECT_NEAR(m1 / kN, 0.0, 5 * std::sqrt(1.0 / kN)) << "seed " << seed;
    EXPECT_NEAR(m2 / kN, 1.0, 5 * std::sqrt(2.0 / kN)) << "seed " << seed;
    EXPECT_NEAR(m4 / kN, 3.0, 5 * std::sqrt(96.0 / kN)) << "seed " << seed;
    const double p_tail = std::erfc(3.6541528853610088 / std::sqrt(2.0));  // 2.6e-4
    EXPECT_NEAR(static_cast<double>(beyond_r) / kN, p_tail, 5 * std::sqrt(p_tail / kN)) << "seed " << seed;
  }
  // The same seed, the same draws; another seed, others.
  ess::Rng a(3), b(3), c(4);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.normalZiggurat(), b.normalZiggurat());
  EXPECT_NE(a.normalZiggurat(), c.normalZiggurat());
}
