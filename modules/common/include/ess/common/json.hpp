#pragma once
// A small JSON value for writing summaries, manifests and benchmark files (ordered keys).

#include <cstdint>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace ess {

class Json {
 public:
  using Array = std::vector<Json>;
  using Object = std::vector<std::pair<std::string, Json>>;  // keeps insertion order

  Json() : v_(nullptr) {}
  Json(std::nullptr_t) : v_(nullptr) {}
  Json(bool b) : v_(b) {}
  Json(int i) : v_(static_cast<double>(i)) {}
  Json(long i) : v_(static_cast<double>(i)) {}
  Json(long long i) : v_(static_cast<double>(i)) {}
  Json(unsigned i) : v_(static_cast<double>(i)) {}
  Json(unsigned long i) : v_(static_cast<double>(i)) {}
  Json(unsigned long long i) : v_(static_cast<double>(i)) {}
  Json(double d) : v_(d) {}
  Json(const char* s) : v_(std::string(s)) {}
  Json(std::string s) : v_(std::move(s)) {}
  Json(Array a) : v_(std::move(a)) {}

  static Json object() { Json j; j.v_ = Object{}; return j; }
  static Json array() { Json j; j.v_ = Array{}; return j; }

  /// Object access: inserts the key when missing (turns null into an object).
  Json& operator[](const std::string& key);
  /// Appends to an array (turns null into an array).
  void push_back(Json v);
  bool isObject() const { return std::holds_alternative<Object>(v_); }
  const Object& items() const { return std::get<Object>(v_); }
  /// Returns the member or nullptr.
  const Json* find(const std::string& key) const;
  double number() const { return std::get<double>(v_); }
  const std::string& string() const { return std::get<std::string>(v_); }

  /// Serializes; indent < 0 gives one line.
  void dump(std::ostream& out, int indent = 2, int depth = 0) const;
  std::string dump(int indent = 2) const;
  /// Parses the JSON this class writes (objects, arrays, strings, numbers, bool, null).
  static Json parse(const std::string& text);

 private:
  std::variant<std::nullptr_t, bool, double, std::string, Array, Object> v_;
};

}  // namespace ess
