// libFuzzer target: the whole import of a published checkpoint up to our model — ZIP archive, restricted
// unpickler, tensor storages, the HA2G layout (args Namespace, Vocab objects, state dicts, alias
// detection) and the --info listing — accepts or fails with ha2g::Error; never crashes, hangs or
// allocates without bound. The first byte picks data loading (odd) or shapes only (--info).
#include <cstddef>
#include <cstdint>
#include <string>

#include "builders.h"
#include "common/error.h"
#include "convert/published.h"
#include "seeds.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  using ha2g::craft::Pickle;
  Pickle big_tuple;  // an args attribute that is a 40-level memoised doubling tuple
  ha2g::craft::doubling_tuple(big_tuple, 40);
  std::string extra = big_tuple.b.substr(2) + Pickle().str("bomb").b.substr(2) + Pickle().get(40).b.substr(2);
  return {{"published.ckpt", std::string(1, char(1)) + ha2g::craft::published_checkpoint()},
          {"published_info.ckpt", std::string(1, char(0)) + ha2g::craft::published_checkpoint()},
          {"vocab_liar.ckpt", std::string(1, char(1)) + ha2g::craft::published_checkpoint(int64_t(1) << 26)},
          {"args_bomb.ckpt", std::string(1, char(0)) + ha2g::craft::published_checkpoint(6, extra)}};
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string path = ha2g::fuzz::scratch_file("input.bin", data + 1, size - 1);
  try {
    auto ck = ha2g::convert::read_published_checkpoint(path, (data[0] & 1) != 0);
    (void)ha2g::convert::describe_published(ck, true);
  } catch (const ha2g::Error&) {
  }
  return 0;
}
