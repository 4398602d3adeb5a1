#include "ess/common/json.hpp"

#include <gtest/gtest.h>

#include <cmath>

using ess::Json;

TEST(Json, DumpKeepsKeyOrderAndTypes) {
  Json j = Json::object();
  j["b"] = 1;
  j["a"] = 2.5;
  j["s"] = "x\"y";
  j["t"] = true;
  j["n"] = nullptr;
  j["arr"].push_back(1);
  j["arr"].push_back("two");
  EXPECT_EQ(j.dump(-1), R"({"b":1,"a":2.5,"s":"x\"y","t":true,"n":null,"arr":[1,"two"]})");
}

TEST(Json, NonFiniteNumbersBecomeNull) {
  Json j = Json::object();
  j["nan"] = std::nan("");
  EXPECT_EQ(j.dump(-1), R"({"nan":null})");
}

TEST(Json, ParseRoundTripAndLookups) {
  Json j = Json::object();
  j["x"] = 0.125;
  j["nested"]["k"] = "v";
  j["list"].push_back(3);
  const Json back = Json::parse(j.dump(2));
  EXPECT_EQ(back.dump(-1), j.dump(-1));
  EXPECT_DOUBLE_EQ(ess::jsonNumber(back, "x"), 0.125);
  EXPECT_EQ(ess::jsonNumber(back, "missing", -1), -1);
  EXPECT_EQ(ess::jsonFind(back, "nested")->at("k").get<std::string>(), "v");
  EXPECT_EQ(ess::jsonFind(back["list"], "x"), nullptr);
  EXPECT_THROW(Json::parse("{\"a\": }"), std::exception);
  EXPECT_THROW(Json::parse("[1, 2] x"), std::exception);
}
