#pragma once
// A byte string written and read field by field (this machine's byte order): the state files a
// process resumes from on the machine that wrote them (issue #16). The reader never reads past
// the end: a cut-short string is a std::invalid_argument naming the field and the byte.

#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace ess {

class ByteWriter {
 public:
  template <class T>
  void pod(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    b_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void count(std::size_t n) { pod<std::uint64_t>(n); }
  void str(const std::string& s) {
    count(s.size());
    b_ += s;
  }
  void xy(const Eigen::Vector2d& v) {
    pod(v.x());
    pod(v.y());
  }
  void raw(const std::string& s) { b_ += s; }
  const std::string& bytes() const { return b_; }
  std::string take() { return std::move(b_); }

 private:
  std::string b_;
};

class ByteReader {
 public:
  /// `what`: the file's name in messages ("mission state"); reading starts at `offset`.
  ByteReader(const std::string& bytes, std::string what, std::size_t offset = 0) : b_(bytes), what_(std::move(what)), p_(offset) {}
  template <class T>
  T pod(const char* field) {
    need(sizeof(T), field);
    T v;
    std::memcpy(&v, &b_[p_], sizeof v);
    p_ += sizeof v;
    return v;
  }
  /// A count of elements of at least `elem_bytes` each: never more than the bytes left can hold.
  std::size_t count(std::size_t elem_bytes, const char* field) {
    const auto n = pod<std::uint64_t>(field);
    if (elem_bytes > 0 && n > (b_.size() - p_) / elem_bytes) need(b_.size() - p_ + 1, field);
    return static_cast<std::size_t>(n);
  }
  std::string str(const char* field) {
    const std::size_t n = count(1, field);
    std::string s = b_.substr(p_, n);
    p_ += n;
    return s;
  }
  Eigen::Vector2d xy(const char* field) {
    const double x = pod<double>(field);
    return {x, pod<double>(field)};
  }
  std::size_t offset() const { return p_; }
  std::size_t left() const { return b_.size() - p_; }
  /// std::invalid_argument "<what>: <message>".
  [[noreturn]] void fail(const std::string& message) const { throw std::invalid_argument(what_ + ": " + message); }

 private:
  void need(std::size_t n, const char* field) const {
    if (n > b_.size() - p_)
      fail(std::string("cut short (") + field + " at byte " + std::to_string(p_) + " of " + std::to_string(b_.size()) + ")");
  }
  const std::string& b_;
  std::string what_;
  std::size_t p_;
};

/// FNV-1a 64 of `n` bytes: the checksum at the end of a state file.
inline std::uint64_t fnv1a64(const char* p, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(p[i])) * 1099511628211ull;
  return h;
}

}  // namespace ess
