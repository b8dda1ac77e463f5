// Shared test helpers (see testing.h).
#include "testing.h"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>

namespace ha2g::test {
namespace fs = std::filesystem;

std::string shared_dir() {
  const char* env = std::getenv("HA2G_SHARED");
  std::string d = env ? env : HA2G_SHARED_DIR;
  std::error_code ec;
  return fs::is_directory(d, ec) ? fs::canonical(d).string() : "";
}

std::string temp_dir(const std::string& tag) {
  fs::path p = fs::temp_directory_path() / ("ha2g_test_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string source_dir() { return HA2G_SOURCE_DIR; }
std::string binary_dir() { return HA2G_BINARY_DIR; }

int run(const std::string& cmd, std::string* out) {
  std::string full = cmd + " 2>&1";
  FILE* p = ::popen(full.c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf;
  std::string o;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) o.append(buf.data(), n);
  int st = ::pclose(p);
  if (out) *out = o;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
}  // namespace ha2g::test
