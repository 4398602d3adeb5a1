#include "ess/common/params.hpp"

#include "ess/common/text.hpp"
#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>
#include <stdexcept>

namespace ess::params {

// ---------------------------------------------------------------------------------------------
// Ranges and formatting

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string formatNumber(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // the shortest text that reads back exactly
  return std::string(buf, r.ptr);
}

std::string Range::text() const {
  const bool lo_inf = std::isinf(lo), hi_inf = std::isinf(hi);
  if (lo_inf && hi_inf) return "any";
  if (hi_inf) return std::string(lo_open ? "> " : ">= ") + formatNumber(lo);
  if (lo_inf) return std::string(hi_open ? "< " : "<= ") + formatNumber(hi);
  return std::string(lo_open ? "(" : "[") + formatNumber(lo) + ", " + formatNumber(hi) + (hi_open ? ")" : "]");
}

namespace {

using ess::trim;

// A finite number written plainly: no units after it, no hexadecimal, no "inf" unless allowed.
double parseNumber(const std::string& v, bool allow_inf = true) {
  const std::string t = trim(v);
  if (t.empty()) throw std::invalid_argument("is empty, not a number");
  if (t.find("0x") != std::string::npos || t.find("0X") != std::string::npos)
    throw std::invalid_argument("is not a decimal number");
  char* end = nullptr;
  const double x = std::strtod(t.c_str(), &end);
  if (end == t.c_str() || *end != '\0') throw std::invalid_argument("is not a number");
  if (std::isnan(x) || (!allow_inf && std::isinf(x))) throw std::invalid_argument("is not a finite number");
  return x;
}

long long parseInteger(const std::string& v, long long lo, long long hi) {
  const double x = parseNumber(v, false);
  if (x != std::floor(x)) throw std::invalid_argument("is not an integer");
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi))
    throw std::invalid_argument("is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<long long>(x);
}

std::vector<std::string> splitWords(const std::string& v) {
  std::string s = v;
  for (auto& c : s)
    if (c == ',' || c == '\t') c = ' ';
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string w;
  while (in >> w) {
    // Written back after a space, such a word would start a comment (found by fuzzing).
    if (w[0] == '#' || w[0] == ';')
      throw std::invalid_argument("has a word starting with '" + w.substr(0, 1) + "' ('" + w + "'), which would start a comment");
    out.push_back(w);
  }
  return out;
}

std::string joinWords(const std::vector<std::string>& w, const char* sep = " ") {
  std::string s;
  for (const auto& x : w) s += (s.empty() ? "" : sep) + x;
  return s;
}

std::size_t levenshtein(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t bd = std::numeric_limits<std::size_t>::max();
  for (const auto& c : candidates) {
    const std::size_t d = levenshtein(word, c);
    if (d < bd) { bd = d; best = c; }
  }
  // Close enough to be a typo: at most a third of the word's letters (and at least 2) differ.
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  return bd <= limit ? best : std::string();
}

// ---------------------------------------------------------------------------------------------
// Document

Document Document::parse(const std::string& text, const std::string& file,
                         std::vector<std::pair<std::string, int>>* includes) {
  Document d;
  d.main_file_ = file;
  std::string section;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  std::set<std::pair<std::string, std::string>> seen;
  while (std::getline(in, raw)) {
    ++line;
    if (line == 1 && raw.size() >= 3 && raw.compare(0, 3, "\xEF\xBB\xBF") == 0) raw.erase(0, 3);  // UTF-8 BOM
    if (raw.find('\0') != std::string::npos) throw ParseError(file, line, "a NUL byte: not a text file");
    std::string s = trim(raw);
    if (s.empty() || s[0] == '#' || s[0] == ';') continue;
    if (s.rfind("@include", 0) == 0) {
      const std::string target = trim(s.substr(8));
      if (!includes) throw ParseError(file, line, "@include is not allowed here");
      if (target.empty()) throw ParseError(file, line, "@include needs a file name");
      includes->emplace_back(target, line);
      continue;
    }
    if (s[0] == '[') {
      const auto close = s.find(']');
      if (close == std::string::npos || trim(s.substr(close + 1)).size() > 0)
        throw ParseError(file, line, "a section header must read [name]: '" + s + "'");
      section = trim(s.substr(1, close - 1));
      if (section.empty()) throw ParseError(file, line, "an empty section name");
      continue;
    }
    const auto eq = s.find('=');
    if (eq == std::string::npos) throw ParseError(file, line, "expected 'key = value' or [section]: '" + s + "'");
    if (section.empty()) throw ParseError(file, line, "'" + trim(s.substr(0, eq)) + "' stands before any [section]");
    Entry e;
    e.section = section;
    e.key = trim(s.substr(0, eq));
    std::string value = s.substr(eq + 1);
    for (const char* mark : {" #", "\t#", " ;", "\t;"}) {  // a comment after the value
      const auto c = value.find(mark);
      if (c != std::string::npos) value.erase(c);
    }
    e.value = trim(value);
    // "key =#x" would be the value "#x" but print it as "key = #x" and it reads back as a
    // comment (found by fuzzing): a value may not start with a comment mark.
    if (!e.value.empty() && (e.value[0] == '#' || e.value[0] == ';'))
      throw ParseError(file, line, "the value of '" + trim(s.substr(0, eq)) + "' starts with '" + e.value.substr(0, 1) +
                                       "': after a space it starts a comment, so no value may begin with # or ;");
    e.file = file;
    e.line = line;
    if (e.key.empty()) throw ParseError(file, line, "an empty key");
    if (!seen.insert({e.section, e.key}).second)
      throw ParseError(file, line, "[" + e.section + "] " + e.key + " is given twice");
    d.entries_.push_back(std::move(e));
  }
  return d;
}

void Document::merge(const Document& other) {
  for (const auto& e : other.entries_) {
    auto it = std::find_if(entries_.begin(), entries_.end(),
                           [&](const Entry& x) { return x.section == e.section && x.key == e.key; });
    if (it != entries_.end()) *it = e;
    else entries_.push_back(e);
  }
  if (main_file_.empty()) main_file_ = other.main_file_;
}

bool Document::hasSection(const std::string& s) const {
  return std::any_of(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.section == s; });
}

std::vector<std::string> Document::sections() const {
  std::vector<std::string> v;
  for (const auto& e : entries_)
    if (std::find(v.begin(), v.end(), e.section) == v.end()) v.push_back(e.section);
  return v;
}

std::vector<std::string> Document::keys(const std::string& s) const {
  std::vector<std::string> v;
  for (const auto& e : entries_)
    if (e.section == s) v.push_back(e.key);
  return v;
}

const Entry* Document::find(const std::string& s, const std::string& k) const {
  for (const auto& e : entries_)
    if (e.section == s && e.key == k) { e.used = true; return &e; }
  return nullptr;
}

std::pair<std::string, int> Document::where(const std::string& s) const {
  for (const auto& e : entries_)
    if (e.section == s) return {e.file, e.line};
  return {main_file_, 0};
}

void Document::fail(const std::string& section, const std::string& message) const {
  const auto [file, line] = where(section);
  throw ParseError(file, line, message);
}

void Document::useSection(const std::string& s) const {
  for (const auto& e : entries_)
    if (e.section == s) e.used = true;
}

void Document::rejectUnused(const std::map<std::string, std::vector<std::string>>& known) const {
  std::vector<std::string> sections;
  for (const auto& [s, _] : known) sections.push_back(s);
  for (const auto& e : entries_) {
    if (e.used) continue;
    const auto it = known.find(e.section);
    if (it == known.end()) {
      const std::string n = nearest(e.section, sections);
      throw ParseError(e.file, e.line, "unknown section [" + e.section + "]" +
                                           (n.empty() ? " (known: " + joinWords(sections, ", ") + ")"
                                                      : " (did you mean [" + n + "]?)"));
    }
    const std::string n = nearest(e.key, it->second);
    throw ParseError(e.file, e.line, "unknown key '" + e.key + "' in [" + e.section + "]" +
                                         (n.empty() ? "" : " (did you mean '" + n + "'?)"));
  }
}

// ---------------------------------------------------------------------------------------------
// Schema

namespace {
Field makeField(const std::string& key, const std::string& unit, const std::string& range, const std::string& meaning) {
  Field f;
  f.key = key;
  f.unit = unit;
  f.range = range;
  f.meaning = meaning;
  return f;
}
}  // namespace

Schema& Schema::section(const std::string& name, const std::string& comment) {
  section_ = name;
  auto it = std::find_if(section_comments_.begin(), section_comments_.end(), [&](const auto& p) { return p.first == name; });
  if (it == section_comments_.end()) section_comments_.emplace_back(name, comment);
  else if (it->second.empty()) it->second = comment;
  return *this;
}

Schema& Schema::addField(Field f) {
  if (section_.empty()) throw std::logic_error("params: field '" + f.key + "' declared before any section");
  f.section = section_;
  if (field(f.section, f.key)) throw std::logic_error("params: [" + f.section + "] " + f.key + " declared twice");
  if (f.get && !f.optional) f.default_text = f.get();
  fields_.push_back(std::move(f));
  return *this;
}

Schema& Schema::number(const std::string& key, double& ref, const std::string& unit, Range r, const std::string& meaning) {
  return scaled(key, ref, 1.0, unit, r, meaning);
}

Schema& Schema::scaled(const std::string& key, double& ref, double scale, const std::string& unit, Range r,
                       const std::string& meaning) {
  double* p = &ref;
  Field f = makeField(key, unit, r.text(), meaning);
  f.get = [p, scale] { return formatNumber(*p / scale); };
  f.set = [p, scale, r](const std::string& v) {
    const double x = parseNumber(v);
    if (!r.contains(x)) throw std::invalid_argument("is out of range (" + r.text() + ")");
    *p = x * scale;
  };
  f.invalid = [p, scale, r] { return r.contains(*p / scale) ? std::string() : "is out of range (" + r.text() + ")"; };
  return addField(std::move(f));
}

Schema& Schema::scaledInt(const std::string& key, std::int64_t& ref, double scale, const std::string& unit, Range r,
                          const std::string& meaning) {
  std::int64_t* p = &ref;
  Field f = makeField(key, unit, r.text(), meaning);
  f.get = [p, scale] { return formatNumber(static_cast<double>(*p) / scale); };
  f.set = [p, scale, r](const std::string& v) {
    const double x = parseNumber(v, false);
    if (!r.contains(x)) throw std::invalid_argument("is out of range (" + r.text() + ")");
    const double y = std::round(x * scale);
    if (!(std::fabs(y) < 9.2e18)) throw std::invalid_argument("is too large");
    *p = static_cast<std::int64_t>(y);
  };
  f.invalid = [p, scale, r] {
    return r.contains(static_cast<double>(*p) / scale) ? std::string() : "is out of range (" + r.text() + ")";
  };
  return addField(std::move(f));
}

Schema& Schema::integer(const std::string& key, int& ref, const std::string& unit, long long lo, long long hi,
                        const std::string& meaning) {
  lo = std::max<long long>(lo, std::numeric_limits<int>::min());
  hi = std::min<long long>(hi, std::numeric_limits<int>::max());
  int* p = &ref;
  Field f = makeField(key, unit, Range{static_cast<double>(lo), static_cast<double>(hi)}.text(), meaning);
  f.get = [p] { return std::to_string(*p); };
  f.set = [p, lo, hi](const std::string& v) { *p = static_cast<int>(parseInteger(v, lo, hi)); };
  f.invalid = [p, lo, hi] { return *p >= lo && *p <= hi ? std::string() : "is out of range"; };
  return addField(std::move(f));
}

Schema& Schema::integer(const std::string& key, long long& ref, const std::string& unit, long long lo, long long hi,
                        const std::string& meaning) {
  long long* p = &ref;
  Field f = makeField(key, unit, Range{static_cast<double>(lo), static_cast<double>(hi)}.text(), meaning);
  f.get = [p] { return std::to_string(*p); };
  f.set = [p, lo, hi](const std::string& v) { *p = parseInteger(v, lo, hi); };
  f.invalid = [p, lo, hi] { return *p >= lo && *p <= hi ? std::string() : "is out of range"; };
  return addField(std::move(f));
}

Schema& Schema::count(const std::string& key, std::uint64_t& ref, const std::string& unit, const std::string& meaning,
                      std::uint64_t hi) {
  std::uint64_t* p = &ref;
  Field f = makeField(key, unit, hi == std::numeric_limits<std::uint64_t>::max() ? ">= 0" : "[0, " + std::to_string(hi) + "]", meaning);
  f.get = [p] { return std::to_string(*p); };
  f.set = [p, hi](const std::string& v) {
    const std::string t = trim(v);
    if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos)
      throw std::invalid_argument("is not a non-negative integer");
    errno = 0;
    const unsigned long long x = std::strtoull(t.c_str(), nullptr, 10);
    if (errno == ERANGE || x > hi) throw std::invalid_argument("is out of range [0, " + std::to_string(hi) + "]");
    *p = x;
  };
  f.invalid = [p, hi] { return *p <= hi ? std::string() : "is out of range"; };
  return addField(std::move(f));
}

Schema& Schema::boolean(const std::string& key, bool& ref, const std::string& meaning) {
  bool* p = &ref;
  Field f = makeField(key, "bool", "true | false", meaning);
  f.get = [p] { return std::string(*p ? "true" : "false"); };
  f.set = [p](const std::string& v) {
    const std::string t = trim(v);
    if (t == "true" || t == "1" || t == "yes") *p = true;
    else if (t == "false" || t == "0" || t == "no") *p = false;
    else throw std::invalid_argument("is not true or false");
  };
  return addField(std::move(f));
}

Schema& Schema::text(const std::string& key, std::string& ref, const std::string& meaning) {
  std::string* p = &ref;
  Field f = makeField(key, "text", "any", meaning);
  f.get = [p] { return *p; };
  f.set = [p](const std::string& v) { *p = trim(v); };
  return addField(std::move(f));
}

Schema& Schema::numbers(const std::string& key, std::vector<double>& ref, const std::string& unit, Range each,
                        const std::string& meaning) {
  std::vector<double>* p = &ref;
  Field f = makeField(key, unit, each.text() == "any" ? "a list" : "a list, each " + each.text(), meaning);
  f.get = [p] {
    std::vector<std::string> w;
    for (double x : *p) w.push_back(formatNumber(x));
    return joinWords(w);
  };
  f.set = [p, each](const std::string& v) {
    std::vector<double> out;
    for (const auto& w : splitWords(v)) {
      const double x = parseNumber(w, false);
      if (!each.contains(x)) throw std::invalid_argument("has " + w + ", out of range (" + each.text() + ")");
      out.push_back(x);
    }
    if (out.empty()) throw std::invalid_argument("is not a non-empty list of numbers");
    *p = out;
  };
  f.invalid = [p, each] {
    if (p->empty()) return std::string("is an empty list");
    for (double x : *p)
      if (!each.contains(x)) return "has " + formatNumber(x) + ", out of range (" + each.text() + ")";
    return std::string();
  };
  return addField(std::move(f));
}

Schema& Schema::words(const std::string& key, std::vector<std::string>& ref, const std::string& meaning) {
  std::vector<std::string>* p = &ref;
  Field f = makeField(key, "words", "a list", meaning);
  f.get = [p] { return joinWords(*p); };
  f.set = [p](const std::string& v) { *p = splitWords(v); };
  return addField(std::move(f));
}

Schema& Schema::optionalNumber(const std::string& key, std::optional<double>& ref, const std::string& unit, Range r,
                               const std::string& meaning) {
  std::optional<double>* p = &ref;
  Field f = makeField(key, unit, r.text(), meaning);
  f.optional = true;
  f.default_text = "unset";
  f.get = [p] { return *p ? formatNumber(**p) : std::string(); };
  f.set = [p, r](const std::string& v) {
    const double x = parseNumber(v, false);
    if (!r.contains(x)) throw std::invalid_argument("is out of range (" + r.text() + ")");
    *p = x;
  };
  f.invalid = [p, r] { return !*p || r.contains(**p) ? std::string() : "is out of range (" + r.text() + ")"; };
  return addField(std::move(f));
}

Schema& Schema::choiceImpl(const std::string& key, const std::vector<std::string>& names, const std::string& meaning,
                           std::function<std::string()> get, std::function<void(std::size_t)> set) {
  Field f = makeField(key, "choice", joinWords(names, " | "), meaning);
  f.get = std::move(get);
  f.set = [names, set](const std::string& v) {
    const std::string t = trim(v);
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == t) { set(i); return; }
    throw std::invalid_argument("is not one of " + joinWords(names, ", "));
  };
  return addField(std::move(f));
}

Schema& Schema::check(std::function<void()> f) {
  checks_.push_back({section_, std::move(f)});
  return *this;
}

Schema& Schema::add(const Schema& other) {
  for (const auto& c : other.section_comments_)
    if (std::none_of(section_comments_.begin(), section_comments_.end(), [&](const auto& p) { return p.first == c.first; }))
      section_comments_.push_back(c);
  for (const auto& f : other.fields_) {
    if (field(f.section, f.key)) throw std::logic_error("params: [" + f.section + "] " + f.key + " declared twice");
    fields_.push_back(f);
  }
  for (const auto& c : other.checks_) checks_.push_back(c);
  return *this;
}

const Field* Schema::field(const std::string& section, const std::string& key) const {
  for (const auto& f : fields_)
    if (f.section == section && f.key == key) return &f;
  return nullptr;
}

void Schema::apply(const Document& doc) const {
  for (const auto& f : fields_) {
    const Entry* e = doc.find(f.section, f.key);
    if (!e) continue;
    try {
      f.set(e->value);
    } catch (const std::invalid_argument& ex) {
      throw ParseError(e->file, e->line, "[" + f.section + "] " + f.key + " = '" + e->value + "' " + ex.what());
    }
  }
  for (const auto& c : checks_) {
    try {
      c.fn();
    } catch (const std::invalid_argument& ex) {
      doc.fail(c.section, "[" + c.section + "] " + ex.what());
    }
  }
}

void Schema::validate() const {
  for (const auto& f : fields_) {
    const std::string why = f.invalid ? f.invalid() : std::string();
    if (!why.empty()) throw std::invalid_argument("[" + f.section + "] " + f.key + " = " + f.get() + " " + why);
  }
  for (const auto& c : checks_) {
    try {
      c.fn();
    } catch (const std::invalid_argument& ex) {
      throw std::invalid_argument("[" + c.section + "] " + ex.what());
    }
  }
}

namespace {
// Wraps a comment to about 100 columns.
void comment(std::ostringstream& out, const std::string& text) {
  std::istringstream in(text);
  std::string w, line = "#";
  while (in >> w) {
    if (line.size() + 1 + w.size() > 100 && line != "#") {
      out << line << "\n";
      line = "#";
    }
    line += " " + w;
  }
  if (line != "#") out << line << "\n";
}
}  // namespace

std::string Schema::print() const {
  std::ostringstream out;
  std::vector<std::string> order;
  for (const auto& f : fields_)
    if (std::find(order.begin(), order.end(), f.section) == order.end()) order.push_back(f.section);
  bool first = true;
  for (const auto& s : order) {
    if (!first) out << "\n";
    first = false;
    out << "[" << s << "]\n";
    for (const auto& c : section_comments_)
      if (c.first == s && !c.second.empty()) comment(out, c.second);
    for (const auto& f : fields_) {
      if (f.section != s) continue;
      std::string head = f.unit;
      head += ", default " + (f.default_text.empty() ? std::string("empty") : f.default_text);
      if (f.range != "any" && f.unit != "bool") head += ", " + f.range;
      comment(out, head + ": " + f.meaning);
      const std::string v = f.get();
      if (f.optional && v.empty()) out << "# " << f.key << " =\n";
      else out << f.key << (v.empty() ? " =" : " = " + v) << "\n";
    }
  }
  return out.str();
}

std::map<std::string, std::vector<std::string>> Schema::known() const {
  std::map<std::string, std::vector<std::string>> k;
  for (const auto& f : fields_) k[f.section].push_back(f.key);
  return k;
}

}  // namespace ess::params
