// libFuzzer target: the .npy parser must reject any malformed input with ha2g::Error, never crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    ha2g::parse_npy(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  } catch (const ha2g::Error&) {
  }
  return 0;
}
