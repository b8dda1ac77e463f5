// Stand-in for libFuzzer's main when the compiler has none (GCC): runs every corpus file through the target,
// then `-runs=N` deterministic mutations of them (bit flips, byte edits, truncation, splicing, duplication).
// Accepts libFuzzer's flag syntax (-runs=, -seed=, -max_len=, -max_total_time=; others are ignored).
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
extern "C" __attribute__((weak)) int LLVMFuzzerInitialize(int* argc, char*** argv);

namespace {
std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void run_one(const std::string& s) { LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(s.data()), s.size()); }
}  // namespace

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  long long runs = 1000, seed = 1, max_len = 1 << 16, max_time = 0;
  std::vector<std::string> inputs;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto val = [&](const char* key, long long* out) {
      size_t k = std::strlen(key);
      if (a.compare(0, k, key) == 0) {
        *out = std::atoll(a.c_str() + k);
        return true;
      }
      return false;
    };
    if (val("-runs=", &runs) || val("-seed=", &seed) || val("-max_len=", &max_len) || val("-max_total_time=", &max_time))
      continue;
    if (!a.empty() && a[0] == '-') continue;
    std::error_code ec;
    if (std::filesystem::is_directory(a, ec)) {
      for (const auto& e : std::filesystem::directory_iterator(a))
        if (e.is_regular_file()) inputs.push_back(slurp(e.path()));
    } else if (std::filesystem::exists(a, ec)) {
      inputs.push_back(slurp(a));
    }
  }
  for (const auto& s : inputs) run_one(s);
  run_one("");
  if (inputs.empty()) inputs.push_back(std::string());
  std::mt19937_64 rng(static_cast<uint64_t>(seed));
  const auto t0 = std::chrono::steady_clock::now();
  for (long long r = 0; r < runs; ++r) {
    std::string s = inputs[rng() % inputs.size()];
    int edits = 1 + int(rng() % 8);
    for (int e = 0; e < edits; ++e) {
      switch (rng() % 7) {
        case 0: if (!s.empty()) s[rng() % s.size()] ^= char(1u << (rng() % 8)); break;
        case 1: if (!s.empty()) s[rng() % s.size()] = char(rng()); break;
        case 2: if (!s.empty()) s.resize(rng() % s.size()); break;
        case 3: s.insert(s.begin() + long(rng() % (s.size() + 1)), char(rng())); break;
        case 4: if (!s.empty()) s.erase(rng() % s.size(), 1 + rng() % 16); break;
        case 5: { const std::string& o = inputs[rng() % inputs.size()];
                  if (!o.empty()) s += o.substr(rng() % o.size(), 1 + rng() % 64); } break;
        case 6: if (!s.empty()) { size_t p = rng() % s.size(); uint32_t v = (rng() % 2) ? 0xFFFFFFFFu : uint32_t(1u << (rng() % 31));
                  for (int k = 0; k < 4 && p + k < s.size(); ++k) s[p + k] = char(v >> (8 * k)); } break;
      }
    }
    if ((long long)s.size() > max_len) s.resize(size_t(max_len));
    run_one(s);
    if (max_time > 0 && std::chrono::steady_clock::now() - t0 > std::chrono::seconds(max_time)) break;
  }
  std::printf("driver: %zu corpus inputs, %lld mutated runs: no crash\n", inputs.size(), runs);
  return 0;
}
