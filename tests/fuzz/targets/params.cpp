// Fuzz target: the INI reader of every parameter file (params::Document::parse, MRPT's INI
// convention, and Schema::apply onto a schema with every kind of key, plus [robot]). Properties:
// parse and apply return or throw ess::ParseError; the effective values printed (what
// --print-params writes) parse and apply again to the same print.
#include "../fuzz_util.hpp"
#include "ess/common/params.hpp"
#include "ess/world/robot.hpp"

#include <optional>

namespace {
enum class Mode { A, B };
struct Config {
  double number = 1, scaled = 0.5, opt_default = 0;
  std::int64_t scaled_int = 1000;
  int integer = 3;
  long long wide = -4;
  std::uint64_t count = 7;
  bool flag = false;
  std::string text = "hello";
  std::vector<double> numbers{0.25, 1};
  std::vector<std::string> words{"a", "b"};
  std::optional<double> maybe;
  Mode mode = Mode::A;
  ess::world::RobotConfig robot;
};
void declareAll(ess::params::Schema& s, Config& c) {
  using namespace ess::params;
  s.section("fuzz", "every kind of key")
      .number("number", c.number, "m", between(-10, 10), "a number")
      .scaled("scaled_deg", c.scaled, 0.017453292519943295, "deg", positive(), "an angle")
      .scaledInt("period_ms", c.scaled_int, 1000, "ms", nonNegative(), "a period")
      .integer("integer", c.integer, "", -5, 5, "an int")
      .integer("wide", c.wide, "", -1000000, 1000000, "a long")
      .count("count", c.count, "", "a count", 100)
      .boolean("flag", c.flag, "a flag")
      .text("text", c.text, "a word")
      .numbers("numbers", c.numbers, "m", fraction(), "some numbers")
      .words("words", c.words, "some words")
      .optionalNumber("maybe", c.maybe, "s", atLeast(0), "an optional number")
      .choice("mode", c.mode, {{"a", Mode::A}, {"b", Mode::B}}, "one of two");
  s.check([&c] { if (c.integer > 4 && c.flag) throw std::invalid_argument("integer > 4 needs flag = false"); });
  ess::world::declare(s, c.robot);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ess;
  const std::string text(reinterpret_cast<const char*>(data), size);
  params::Document doc;
  std::vector<std::pair<std::string, int>> includes;
  if (!fuzz::readsOrRejects("Document::parse", [&] { doc = params::Document::parse(text, "fuzz.ini", &includes); })) return 0;
  Config c;
  params::Schema s;
  declareAll(s, c);
  if (!fuzz::readsOrRejects("Schema::apply", [&] { s.apply(doc); doc.rejectUnused(s.known()); })) return 0;
  const std::string printed = s.print();
  Config c2;
  params::Schema s2;
  declareAll(s2, c2);
  if (!fuzz::readsOrRejects("Schema::apply (printed)", [&] { s2.apply(params::Document::parse(printed, "printed.ini")); }))
    fuzz::bug("the printed parameters do not read back:\n" + printed);
  if (s2.print() != printed) fuzz::bug("the printed parameters read back to other values:\n" + printed + "\n---\n" + s2.print());
  return 0;
}
