// libFuzzer target: a dataset folder's data.mdb from outside. LMDB itself trusts its pages, so the file is
// checked first (check_lmdb_file); whatever passes is opened with LMDB and every record read — a crash here
// means the check let through a page LMDB cannot handle. Errors must be ha2g::Error.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "data/store.h"
#include "seeds.h"
#include "small_dataset.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  const std::string dir = std::filesystem::temp_directory_path().string() + "/ha2g_fuzz_lmdb_seed";
  ha2g::remove_tree(dir);
  ha2g::craft::write_small_dataset(dir, 2);
  std::string mdb = ha2g::read_file(dir + "/data.mdb");
  ha2g::remove_tree(dir);
  return {{"small.mdb", mdb}, {"truncated.mdb", mdb.substr(0, mdb.size() / 2)}};
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ha2g::fuzz::scratch_file("data.mdb", data, size);
  const std::string dir = std::filesystem::path(path).parent_path().string();
  try {
    auto ds = ha2g::data::Dataset::open(dir);
    for (int sp = 0; sp < ha2g::data::kNumSplits; ++sp)
      for (int64_t i = 0; i < ds->size(sp) && i < 64; ++i) {
        try {
          (void)ds->sample(sp, i);
        } catch (const ha2g::Error&) {
        }
      }
  } catch (const ha2g::Error&) {
  }
  return 0;
}
