// Error type and helpers: every user-facing failure is one line "error: <file>: <what>".
#pragma once
#include <stdexcept>
#include <cstdint>
#include <string>
#include <vector>

namespace ha2g {

// An error caused by input (a file, a config, an argument). `where` names the file or option.
class Error : public std::runtime_error {
 public:
  Error(std::string where, std::string what)
      : std::runtime_error(where.empty() ? what : where + ": " + what), where_(std::move(where)), what_(std::move(what)) {}
  const std::string& where() const { return where_; }
  const std::string& detail() const { return what_; }

 private:
  std::string where_, what_;
};

[[noreturn]] void fail(const std::string& where, const std::string& what);

// Checks a condition on input data; throws Error(where, what) when false.
inline void require(bool cond, const std::string& where, const std::string& what) {
  if (!cond) fail(where, what);
}

// Human readable shape, e.g. "[2, 34, 126]".
std::string shape_str(const std::vector<int64_t>& shape);

}  // namespace ha2g
