#pragma once
// Errors that carry their context: the file, the line, what was expected.

#include <stdexcept>
#include <string>

namespace ess {

/// An input file is malformed. what() reads "FILE:LINE: MESSAGE" (or "FILE: MESSAGE" for line 0).
class ParseError : public std::runtime_error {
 public:
  ParseError(std::string file, int line, const std::string& message)
      : std::runtime_error(format(file, line, message)), file_(std::move(file)), line_(line) {}
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  static std::string format(const std::string& f, int l, const std::string& m) {
    return l > 0 ? f + ":" + std::to_string(l) + ": " + m : f + ": " + m;
  }
  std::string file_;
  int line_;
};

/// A file or directory cannot be read or written.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace ess
