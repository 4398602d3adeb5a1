#pragma once
// The configuration layer: every parameter is declared once, with its section, key, unit,
// default, valid range and meaning. Reading and validating an INI file, the comments of
// params/*.ini and every tool's --print-params all come from that one declaration.
//
// A config struct keeps its defaults in its member initialisers (written once) and gets a
// declaration function next to it:
//
//   void declare(params::Schema& s, PkConfig& c) {
//     s.section("pk", "Prior-Knowledge phase (Sec. 3.3)");
//     s.number("candidate_step_m", c.candidate_step_m, "m", params::positive(), "candidate subsampling step");
//     ...
//   }
//
// A Schema built on a default-constructed struct records each default as it binds the member.
// Applied to a Document (an INI file parsed with line numbers), it sets the members, checks
// every range, and reports an unknown section or key as an error naming the file, the line and
// the nearest valid key. Pure C++: parsing text, no files (ess::io reads the files).

#include "ess/common/error.hpp"

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ess::params {

/// A closed or open interval for numbers; `text()` reads "> 0", "[0, 1]", "any".
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  bool contains(double v) const;
  std::string text() const;
};
inline Range any() { return {}; }
inline Range positive() { return {0, std::numeric_limits<double>::infinity(), true, false}; }
inline Range nonNegative() { return {0, std::numeric_limits<double>::infinity(), false, false}; }
inline Range atLeast(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
inline Range between(double lo, double hi) { return {lo, hi, false, false}; }
inline Range fraction() { return between(0, 1); }

/// One entry of an INI file: where it stands and what it says.
struct Entry {
  std::string section, key, value;
  std::string file;
  int line = 0;
  mutable bool used = false;
};

/// An INI file (MRPT's convention: `[section]`, `key = value`, `#` or `;` comments, also after a
/// value when preceded by a space) parsed with the place of every entry. `@include FILE` lines
/// are resolved by the reader in ess::io; this class only holds the entries. A duplicate key in
/// one section, a line that is neither, a key before any section, or a value that starts with
/// `#` or `;` (ambiguous with a comment) is a ParseError.
class Document {
 public:
  Document() = default;
  /// Parses `text` as the contents of `file` (for messages). Lines "@include X" are returned in
  /// `includes` (with their line) when it is given, else they are an error.
  static Document parse(const std::string& text, const std::string& file,
                        std::vector<std::pair<std::string, int>>* includes = nullptr);
  /// Adds the entries of `other`; an entry of `other` replaces the same section/key (a file
  /// overrides what it includes).
  void merge(const Document& other);

  const std::vector<Entry>& entries() const { return entries_; }
  bool hasSection(const std::string& s) const;
  std::vector<std::string> sections() const;  ///< in order of appearance
  std::vector<std::string> keys(const std::string& s) const;
  /// The entry or nullptr; marks it used.
  const Entry* find(const std::string& s, const std::string& k) const;
  /// Where a section starts (its first entry), or the main file with line 0.
  std::pair<std::string, int> where(const std::string& s) const;
  /// A ParseError at the section's first entry.
  [[noreturn]] void fail(const std::string& section, const std::string& message) const;
  /// Marks every entry of a section used (sections whose keys are data: a marker map's ids).
  void useSection(const std::string& s) const;
  /// Every entry not used by a schema or a reader is an error naming file:line and the nearest
  /// known section or key among `known` ("section" -> keys).
  void rejectUnused(const std::map<std::string, std::vector<std::string>>& known) const;
  std::string mainFile() const { return main_file_; }
  void setMainFile(std::string f) { main_file_ = std::move(f); }

 private:
  std::vector<Entry> entries_;
  std::string main_file_;
};

/// The declaration of one parameter.
struct Field {
  std::string section, key, unit, range, meaning;
  std::string default_text;
  bool optional = false;                                 ///< may stay unset (no default)
  std::function<std::string()> get;                      ///< the current value, as written
  std::function<void(const std::string&)> set;           ///< parses and checks; throws std::invalid_argument("is not ...")
  std::function<std::string()> invalid;                  ///< why the current value is out of range ("" when valid)
};

/// The declarations of one or more config structs (references to their members).
class Schema {
 public:
  /// Starts a section; `comment` is printed above it.
  Schema& section(const std::string& name, const std::string& comment = "");
  const std::string& currentSection() const { return section_; }

  Schema& number(const std::string& key, double& ref, const std::string& unit, Range r, const std::string& meaning);
  /// A number written in `unit` and held as `ref` = value * `scale` (deg -> rad, ms -> us, ...).
  Schema& scaled(const std::string& key, double& ref, double scale, const std::string& unit, Range r,
                 const std::string& meaning);
  Schema& scaledInt(const std::string& key, std::int64_t& ref, double scale, const std::string& unit, Range r,
                    const std::string& meaning);
  Schema& integer(const std::string& key, int& ref, const std::string& unit, long long lo, long long hi,
                  const std::string& meaning);
  Schema& integer(const std::string& key, long long& ref, const std::string& unit, long long lo, long long hi,
                  const std::string& meaning);
  /// A non-negative integer (seeds, counts) up to `hi`.
  Schema& count(const std::string& key, std::uint64_t& ref, const std::string& unit, const std::string& meaning,
                std::uint64_t hi = std::numeric_limits<std::uint64_t>::max());
  Schema& boolean(const std::string& key, bool& ref, const std::string& meaning);
  Schema& text(const std::string& key, std::string& ref, const std::string& meaning);
  Schema& numbers(const std::string& key, std::vector<double>& ref, const std::string& unit, Range each,
                  const std::string& meaning);
  Schema& words(const std::string& key, std::vector<std::string>& ref, const std::string& meaning);
  /// An optional number: unset (commented out in params files) unless the file gives it.
  Schema& optionalNumber(const std::string& key, std::optional<double>& ref, const std::string& unit, Range r,
                         const std::string& meaning);
  /// One of the names; `ref` takes the paired value.
  template <class E>
  Schema& choice(const std::string& key, E& ref, const std::vector<std::pair<std::string, E>>& names,
                 const std::string& meaning) {
    std::vector<std::string> n;
    for (const auto& p : names) n.push_back(p.first);
    auto names_copy = names;
    E* ptr = &ref;
    return choiceImpl(key, n, meaning, [ptr, names_copy]() -> std::string {
      for (const auto& p : names_copy) if (p.second == *ptr) return p.first;
      return "?";
    }, [ptr, names_copy](std::size_t i) { *ptr = names_copy[i].second; });
  }
  /// A check across fields, run after a document is applied; it throws std::invalid_argument
  /// with a message that names the keys. Reported as an error at the section's place.
  Schema& check(std::function<void()> f);

  /// Appends another struct's declarations (e.g. a shared [robot] section).
  Schema& add(const Schema& other);

  const std::vector<Field>& fields() const { return fields_; }
  const Field* field(const std::string& section, const std::string& key) const;

  /// Sets every declared field the document gives (marking its entries used) and runs the
  /// checks. Errors are ParseError naming the entry's file and line.
  void apply(const Document& doc) const;
  /// Runs the range checks and cross checks on the current values (programmatic configs).
  void validate() const;

  /// The effective values as an INI file with each key's unit, default, range and meaning in a
  /// comment above it: the format of params/*.ini and of --print-params.
  std::string print() const;
  /// "section" -> keys, for suggestions.
  std::map<std::string, std::vector<std::string>> known() const;

 private:
  Schema& addField(Field f);
  Schema& choiceImpl(const std::string& key, const std::vector<std::string>& names, const std::string& meaning,
                     std::function<std::string()> get, std::function<void(std::size_t)> set);
  std::string section_;
  std::vector<Field> fields_;
  std::vector<std::pair<std::string, std::string>> section_comments_;
  struct Check {
    std::string section;
    std::function<void()> fn;
  };
  std::vector<Check> checks_;
};

/// The Levenshtein-nearest of `candidates` to `word` ("" when none is close).
std::string nearest(const std::string& word, const std::vector<std::string>& candidates);

/// Formats a number as parameter files write it (shortest exact round trip).
std::string formatNumber(double v);

}  // namespace ess::params
