// Helpers shared by the test suites: locations of ../shared, the build, temp folders.
#pragma once
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace ha2g::test {
// ../shared beside the checkout ("" when absent).
std::string shared_dir();
// A fresh empty temporary directory for one test.
std::string temp_dir(const std::string& tag);
std::string source_dir();
std::string binary_dir();
// Runs a shell command, returns its exit status; output captured into `out` when given.
int run(const std::string& cmd, std::string* out = nullptr);
}  // namespace ha2g::test

// Skips the current test with a clear message when ../shared (or a file inside it) is missing.
#define HA2G_REQUIRE_SHARED(rel)                                                                 \
  do {                                                                                          \
    if (ha2g::test::shared_dir().empty() ||                                                     \
        !std::filesystem::exists(ha2g::test::shared_dir() + "/" + (rel)))                       \
      GTEST_SKIP() << "../shared/" << (rel) << " not found: parity/data tests need ../shared"; \
  } while (0)
