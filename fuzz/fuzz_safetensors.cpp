// libFuzzer target: the safetensors parser must reject any malformed input with ha2g::Error, never crash.
#include <torch/torch.h>

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "io/safetensors.h"
#include "seeds.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::string good = ha2g::serialize_safetensors(
      {{"a", torch::arange(6, torch::kFloat32).reshape({2, 3})}, {"b", torch::arange(3, torch::kInt64)},
       {"c", torch::zeros({2}, torch::kFloat16)}},
      {{"fixture", "x"}});
  ha2g::fuzz::write_seeds_if_asked({{"good.safetensors", good},
                                    {"truncated.safetensors", good.substr(0, good.size() - 5)},
                                    {"header_only.safetensors", good.substr(0, 40)}});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    ha2g::parse_safetensors(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  } catch (const ha2g::Error&) {
  }
  return 0;
}
