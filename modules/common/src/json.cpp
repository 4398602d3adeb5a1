#include "ess/common/json.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace ess {

Json& Json::operator[](const std::string& key) {
  if (std::holds_alternative<std::nullptr_t>(v_)) v_ = Object{};
  auto& obj = std::get<Object>(v_);
  for (auto& kv : obj)
    if (kv.first == key) return kv.second;
  obj.emplace_back(key, Json());
  return obj.back().second;
}

void Json::push_back(Json v) {
  if (std::holds_alternative<std::nullptr_t>(v_)) v_ = Array{};
  std::get<Array>(v_).push_back(std::move(v));
}

const Json* Json::find(const std::string& key) const {
  if (!isObject()) return nullptr;
  for (const auto& kv : std::get<Object>(v_))
    if (kv.first == key) return &kv.second;
  return nullptr;
}

namespace {
void writeString(std::ostream& out, const std::string& s) {
  out << '"';
  for (char c : s) {
    switch (c) {
      case '"': out << "\\\""; break;
      case '\\': out << "\\\\"; break;
      case '\n': out << "\\n"; break;
      case '\t': out << "\\t"; break;
      case '\r': out << "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out << buf;
        } else {
          out << c;
        }
    }
  }
  out << '"';
}
void newline(std::ostream& out, int indent, int depth) {
  if (indent < 0) return;
  out << '\n' << std::string(static_cast<std::size_t>(indent * depth), ' ');
}
}  // namespace

void Json::dump(std::ostream& out, int indent, int depth) const {
  if (std::holds_alternative<std::nullptr_t>(v_)) {
    out << "null";
  } else if (auto b = std::get_if<bool>(&v_)) {
    out << (*b ? "true" : "false");
  } else if (auto d = std::get_if<double>(&v_)) {
    if (!std::isfinite(*d)) {
      out << "null";  // JSON has no NaN/Inf
    } else if (*d == std::floor(*d) && std::fabs(*d) < 1e15) {
      out << static_cast<long long>(*d);
    } else {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.10g", *d);
      out << buf;
    }
  } else if (auto s = std::get_if<std::string>(&v_)) {
    writeString(out, *s);
  } else if (auto a = std::get_if<Array>(&v_)) {
    if (a->empty()) { out << "[]"; return; }
    out << '[';
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (i) out << ',';
      newline(out, indent, depth + 1);
      (*a)[i].dump(out, indent, depth + 1);
    }
    newline(out, indent, depth);
    out << ']';
  } else {
    const auto& o = std::get<Object>(v_);
    if (o.empty()) { out << "{}"; return; }
    out << '{';
    for (std::size_t i = 0; i < o.size(); ++i) {
      if (i) out << ',';
      newline(out, indent, depth + 1);
      writeString(out, o[i].first);
      out << (indent < 0 ? ":" : ": ");
      o[i].second.dump(out, indent, depth + 1);
    }
    newline(out, indent, depth);
    out << '}';
  }
}

std::string Json::dump(int indent) const {
  std::ostringstream s;
  dump(s, indent, 0);
  return s.str();
}

namespace {
struct Parser {
  const std::string& t;
  std::size_t i = 0;
  [[noreturn]] void fail(const std::string& what) {
    throw std::runtime_error("JSON parse error at offset " + std::to_string(i) + ": " + what);
  }
  void ws() { while (i < t.size() && std::isspace(static_cast<unsigned char>(t[i]))) ++i; }
  bool eat(char c) { ws(); if (i < t.size() && t[i] == c) { ++i; return true; } return false; }
  std::string str() {
    if (!eat('"')) fail("expected a string");
    std::string s;
    while (i < t.size() && t[i] != '"') {
      if (t[i] == '\\' && i + 1 < t.size()) {
        ++i;
        switch (t[i]) {
          case 'n': s += '\n'; break;
          case 't': s += '\t'; break;
          case 'r': s += '\r'; break;
          case 'u': s += static_cast<char>(std::stoi(t.substr(i + 1, 4), nullptr, 16)); i += 4; break;
          default: s += t[i];
        }
        ++i;
      } else {
        s += t[i++];
      }
    }
    if (i >= t.size()) fail("unterminated string");
    ++i;
    return s;
  }
  Json value() {
    ws();
    if (i >= t.size()) fail("unexpected end");
    const char c = t[i];
    if (c == '{') {
      ++i;
      Json o = Json::object();
      if (eat('}')) return o;
      do {
        ws();
        std::string k = str();
        if (!eat(':')) fail("expected ':'");
        o[k] = value();
      } while (eat(','));
      if (!eat('}')) fail("expected '}'");
      return o;
    }
    if (c == '[') {
      ++i;
      Json a = Json::array();
      if (eat(']')) return a;
      do { a.push_back(value()); } while (eat(','));
      if (!eat(']')) fail("expected ']'");
      return a;
    }
    if (c == '"') return Json(str());
    if (t.compare(i, 4, "true") == 0) { i += 4; return Json(true); }
    if (t.compare(i, 5, "false") == 0) { i += 5; return Json(false); }
    if (t.compare(i, 4, "null") == 0) { i += 4; return Json(); }
    std::size_t used = 0;
    double d = 0;
    try { d = std::stod(t.substr(i, 40), &used); } catch (...) { fail("expected a value"); }
    i += used;
    return Json(d);
  }
};
}  // namespace

Json Json::parse(const std::string& text) {
  Parser p{text};
  Json v = p.value();
  p.ws();
  if (p.i != text.size()) p.fail("trailing characters");
  return v;
}

}  // namespace ess
