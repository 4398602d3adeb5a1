// The project's Mersenne Twister against the standard library's: the same numbers and the same
// state text (saved missions hold that text), whichever twist the CPU runs.
#include "ess/common/rng.hpp"

#include <gtest/gtest.h>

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
