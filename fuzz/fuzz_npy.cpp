// libFuzzer target: the .npy parser must reject any malformed input with ha2g::Error, never crash.
#include <torch/torch.h>

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "io/npy.h"
#include "seeds.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::string f32 = ha2g::serialize_npy(torch::arange(24, torch::kFloat32).reshape({2, 4, 3}));
  std::string i64 = ha2g::serialize_npy(torch::arange(5, torch::kInt64));
  ha2g::fuzz::write_seeds_if_asked({{"f32.npy", f32}, {"i64.npy", i64}, {"cut.npy", f32.substr(0, f32.size() - 7)}});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    ha2g::parse_npy(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  } catch (const ha2g::Error&) {
  }
  return 0;
}
