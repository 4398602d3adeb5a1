#include "ess/common/cli.hpp"

#include <gtest/gtest.h>

namespace {
ess::Args parse(std::vector<std::string> v) {
  static std::vector<std::string> store;
  store = v;
  std::vector<char*> argv;
  for (auto& s : store) argv.push_back(s.data());
  return ess::Args(static_cast<int>(argv.size()), argv.data(), 1, {"force"}, {"out", "seed"});
}
}  // namespace

TEST(Args, ParsesPositionalsOptionsAndFlags) {
  const auto a = parse({"tool", "world", "--out", "dir", "--seed=7", "--force"});
  ASSERT_EQ(a.positional().size(), 1u);
  EXPECT_EQ(a.positional()[0], "world");
  EXPECT_EQ(a.get("out", ""), "dir");
  EXPECT_EQ(a.integer("seed", 0), 7);
  EXPECT_TRUE(a.flag("force"));
}

TEST(Args, RejectsUnknownAndMissingValues) {
  EXPECT_THROW(parse({"tool", "--bogus"}), ess::UsageError);
  EXPECT_THROW(parse({"tool", "--out"}), ess::UsageError);
  EXPECT_THROW(parse({"tool", "--force=1"}), ess::UsageError);
  EXPECT_THROW(parse({"tool", "--seed", "x"}).integer("seed", 0), ess::UsageError);
}

TEST(Args, KeepsPositionalOrderAndLastValueWins) {
  const auto a = parse({"tool", "a", "--out", "x", "b", "--out=y", "-3.5", "c"});
  EXPECT_EQ(a.positional(), (std::vector<std::string>{"a", "b", "-3.5", "c"}));
  EXPECT_EQ(a.get("out", ""), "y");
  EXPECT_FALSE(a.flag("force"));
  EXPECT_EQ(a.get("seed", "none"), "none");
}
