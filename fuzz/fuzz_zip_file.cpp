// libFuzzer target: ZipReader::open on a file (libzip's file source and our own walk of the central
// directory over pread) must reject any malformed archive with ha2g::Error, read what it accepts within its
// budgets, and never crash, hang or allocate without bound.
#include <cstddef>
#include <cstdint>
#include <string>

#include "builders.h"
#include "common/error.h"
#include "io/zip_reader.h"
#include "seeds.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  using ha2g::craft::RawEntry;
  ha2g::fuzz::write_seeds_if_asked(
      {{"stored.zip", ha2g::craft::make_zip({{"a/data.pkl", "abc"}, {"a/data/0", std::string(64, '\1')}})},
       {"deflate.zip", ha2g::craft::make_zip({{"x", std::string(5000, 'x')}, {"y", "yy"}}, true)},
       {"raw.zip", ha2g::craft::raw_zip({RawEntry{"a", 0, "AAAA"}, RawEntry{"b", 0, "BB"}})},
       {"reordered.zip", ha2g::craft::raw_zip({RawEntry{"a", 0, "AAAA"}, RawEntry{"b", 0, "BB"}}, {1, 0})},
       {"liar.zip", ha2g::craft::raw_zip({RawEntry{"big", 8, std::string(1000, '\3'), uint64_t(1) << 20}})}});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ha2g::fuzz::scratch_file("input.zip", data, size);
  try {
    ha2g::ZipReader z = ha2g::ZipReader::open(path);
    for (const auto& e : z.entries()) {
      try {
        (void)z.read(e);
      } catch (const ha2g::Error&) {
      }
    }
  } catch (const ha2g::Error&) {
  }
  return 0;
}
