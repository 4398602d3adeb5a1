// The configuration layer: one declaration gives reading, range checks, unknown-key errors with
// the nearest key, and the printed parameter file.
#include "ess/common/params.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

using namespace ess;

namespace {
constexpr double kPi = 3.14159265358979323846;

enum class Mode { Fast, Exact };

struct Demo {
  double radius_m = 0.6;
  int count = 15;
  std::uint64_t seed = 1;
  bool flag = true;
  std::string name = "x";
  Mode mode = Mode::Fast;
  std::vector<double> list{0.01, 0.02};
  double angle_rad = 0.5 * kPi / 180.0;
  std::optional<double> start;
};

params::Schema schemaOf(Demo& d) {
  params::Schema s;
  s.section("demo", "a section for tests");
  s.number("radius_m", d.radius_m, "m", params::positive(), "a radius");
  s.integer("count", d.count, "count", 1, 1000, "how many");
  s.count("seed", d.seed, "integer", "a seed");
  s.boolean("flag", d.flag, "a flag");
  s.text("name", d.name, "a name");
  s.choice("mode", d.mode, {{"fast", Mode::Fast}, {"exact", Mode::Exact}}, "the mode");
  s.numbers("list_m", d.list, "m", params::positive(), "thresholds");
  s.scaled("angle_deg", d.angle_rad, kPi / 180.0, "deg", params::between(0, 90), "an angle");
  s.optionalNumber("start_m", d.start, "m", params::any(), "a start");
  s.check([&d] {
    if (d.count > 100 && d.flag) throw std::invalid_argument("count > 100 needs flag = false");
  });
  return s;
}

std::string errorOf(const std::string& text) {
  Demo d;
  const auto s = schemaOf(d);
  try {
    const auto doc = params::Document::parse(text, "demo.ini");
    s.apply(doc);
    doc.rejectUnused(s.known());
  } catch (const ParseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ParamsTest, ReadsEveryKindAndKeepsDefaultsOtherwise) {
  Demo d;
  const auto s = schemaOf(d);
  const auto doc = params::Document::parse(
      "# comment\n[demo]\nradius_m = 0.45  # inline comment\ncount=20\nseed = 18446744073709551615\nflag = no\n"
      "name = hello world\nmode = exact\nlist_m = 0.005, 0.01 0.05\nangle_deg = 45\nstart_m = -3\n",
      "demo.ini");
  s.apply(doc);
  doc.rejectUnused(s.known());
  EXPECT_DOUBLE_EQ(d.radius_m, 0.45);
  EXPECT_EQ(d.count, 20);
  EXPECT_EQ(d.seed, 18446744073709551615ULL);
  EXPECT_FALSE(d.flag);
  EXPECT_EQ(d.name, "hello world");
  EXPECT_EQ(d.mode, Mode::Exact);
  EXPECT_EQ(d.list, (std::vector<double>{0.005, 0.01, 0.05}));
  EXPECT_NEAR(d.angle_rad, kPi / 4, 1e-15);
  ASSERT_TRUE(d.start.has_value());
  EXPECT_EQ(*d.start, -3);

  Demo e;
  const auto s2 = schemaOf(e);
  s2.apply(params::Document::parse("[demo]\n", "empty.ini"));
  EXPECT_EQ(e.radius_m, 0.6);
  EXPECT_FALSE(e.start.has_value());
}

TEST(ParamsTest, UnknownKeyNamesFileLineAndNearestKey) {
  EXPECT_EQ(errorOf("[demo]\nradius_m = 1\nraduis_m = 2\n"),
            "demo.ini:3: unknown key 'raduis_m' in [demo] (did you mean 'radius_m'?)");
  EXPECT_EQ(errorOf("[dmeo]\nradius_m = 1\n"), "demo.ini:2: unknown section [dmeo] (did you mean [demo]?)");
  EXPECT_NE(errorOf("[elsewhere]\nx = 1\n").find("demo.ini:2: unknown section [elsewhere] (known: demo)"),
            std::string::npos);
  EXPECT_EQ(errorOf("[demo]\nzzzzzzzz = 1\n"), "demo.ini:2: unknown key 'zzzzzzzz' in [demo]");
}

TEST(ParamsTest, BadValuesNameTheFileLineAndRange) {
  EXPECT_EQ(errorOf("[demo]\nradius_m = 0\n"), "demo.ini:2: [demo] radius_m = '0' is out of range (> 0)");
  EXPECT_EQ(errorOf("[demo]\nradius_m = 3 ft\n"), "demo.ini:2: [demo] radius_m = '3 ft' is not a number");
  EXPECT_EQ(errorOf("[demo]\ncount = 0x10\n"), "demo.ini:2: [demo] count = '0x10' is not a decimal number");
  EXPECT_EQ(errorOf("[demo]\ncount = 1e18\n"), "demo.ini:2: [demo] count = '1e18' is out of range [1, 1000]");
  EXPECT_EQ(errorOf("[demo]\ncount = 2.5\n"), "demo.ini:2: [demo] count = '2.5' is not an integer");
  EXPECT_EQ(errorOf("[demo]\nseed = -1\n"), "demo.ini:2: [demo] seed = '-1' is not a non-negative integer");
  EXPECT_EQ(errorOf("[demo]\nflag = maybe\n"), "demo.ini:2: [demo] flag = 'maybe' is not true or false");
  EXPECT_EQ(errorOf("[demo]\nmode = slow\n"), "demo.ini:2: [demo] mode = 'slow' is not one of fast, exact");
  EXPECT_EQ(errorOf("[demo]\nlist_m = 0.1 -1\n"), "demo.ini:2: [demo] list_m = '0.1 -1' has -1, out of range (> 0)");
  EXPECT_EQ(errorOf("[demo]\nradius_m = nan\n"), "demo.ini:2: [demo] radius_m = 'nan' is not a finite number");
  EXPECT_EQ(errorOf("[demo]\ncount = 200\n"), "demo.ini:2: [demo] count > 100 needs flag = false");
}

TEST(ParamsTest, SyntaxErrorsAndDuplicates) {
  EXPECT_EQ(errorOf("[demo]\nradius_m = 1\nradius_m = 2\n"), "demo.ini:3: [demo] radius_m is given twice");
  EXPECT_EQ(errorOf("radius_m = 1\n"), "demo.ini:1: 'radius_m' stands before any [section]");
  EXPECT_EQ(errorOf("[demo\n"), "demo.ini:1: a section header must read [name]: '[demo'");
  EXPECT_EQ(errorOf("[demo]\njust words\n"), "demo.ini:2: expected 'key = value' or [section]: 'just words'");
  EXPECT_EQ(errorOf("\xEF\xBB\xBF[demo]\nradius_m = 2\n"), "");  // a UTF-8 BOM is not part of the text
}

// Found by fuzzing (tests/fuzz/regressions/params): "words =#x" read as the value "#x", which
// --print-params writes as "words = #x", a comment when read back.
TEST(ParamsTest, AValueStartingWithACommentMarkIsAnErrorNamingTheLine) {
  EXPECT_EQ(errorOf("[demo]\nradius_m =#2\n"),
            "demo.ini:2: the value of 'radius_m' starts with '#': after a space it starts a comment, so no value may begin with # or ;");
  EXPECT_EQ(errorOf("[demo]\nradius_m=;2\n").rfind("demo.ini:2: the value of 'radius_m' starts with ';'", 0), 0u);
  EXPECT_EQ(errorOf("[demo]\nradius_m = 2 # a comment\n"), "");
}

// Found by fuzzing: "words = a,# b" split into the words "a", "#", "b", printed as "a # b".
TEST(ParamsTest, AListWordStartingWithACommentMarkIsAnError) {
  std::vector<std::string> w;
  params::Schema s;
  s.section("demo").words("names", w, "some names");
  EXPECT_NO_THROW(s.apply(params::Document::parse("[demo]\nnames = a, b\tc\n", "demo.ini")));
  EXPECT_EQ(w, (std::vector<std::string>{"a", "b", "c"}));
  try {
    s.apply(params::Document::parse("[demo]\nnames = a,# b\n", "demo.ini"));
    FAIL() << "accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("demo.ini:2:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("has a word starting with '#'"), std::string::npos) << e.what();
  }
}

TEST(ParamsTest, PrintsEffectiveValuesWithUnitDefaultRangeMeaning) {
  Demo d;
  const auto s = schemaOf(d);
  s.apply(params::Document::parse("[demo]\nradius_m = 0.45\n", "demo.ini"));
  const std::string out = s.print();
  EXPECT_NE(out.find("[demo]\n# a section for tests\n"), std::string::npos) << out;
  EXPECT_NE(out.find("# m, default 0.6, > 0: a radius\nradius_m = 0.45\n"), std::string::npos) << out;
  EXPECT_NE(out.find("# choice, default fast, fast | exact: the mode\nmode = fast\n"), std::string::npos) << out;
  EXPECT_NE(out.find("angle_deg = 0.5\n"), std::string::npos) << out;
  EXPECT_NE(out.find("# start_m =\n"), std::string::npos) << out;
  // What print() writes reads back to the same values.
  Demo e;
  const auto s2 = schemaOf(e);
  s2.apply(params::Document::parse(out, "printed.ini"));
  EXPECT_EQ(s2.print(), out);
}

TEST(ParamsTest, ValidateChecksProgrammaticValuesWithoutChangingThem) {
  Demo d;
  const auto s = schemaOf(d);
  EXPECT_NO_THROW(s.validate());
  const double before = d.angle_rad;
  s.validate();
  EXPECT_EQ(d.angle_rad, before);
  d.radius_m = -1;
  EXPECT_THROW(s.validate(), std::invalid_argument);
}

TEST(ParamsTest, LaterFileOverridesIncludedOne) {
  auto base = params::Document::parse("[demo]\nradius_m = 1\ncount = 3\n", "base.ini");
  const auto top = params::Document::parse("[demo]\ncount = 4\n", "top.ini");
  base.merge(top);
  Demo d;
  schemaOf(d).apply(base);
  EXPECT_EQ(d.radius_m, 1);
  EXPECT_EQ(d.count, 4);
  EXPECT_EQ(base.find("demo", "count")->file, "top.ini");
}

TEST(ParamsTest, NearestNeedsACloseWord) {
  EXPECT_EQ(params::nearest("resolutoin_m", {"resolution_m", "seed"}), "resolution_m");
  EXPECT_EQ(params::nearest("ofline", {"offline", "nbs", "pk"}), "offline");
  EXPECT_EQ(params::nearest("chek", {"check", "report"}), "check");
  EXPECT_EQ(params::nearest("completely_else", {"seed"}), "");
}
