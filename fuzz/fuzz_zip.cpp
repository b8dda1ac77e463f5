// libFuzzer target: the ZIP reader and the PyTorch checkpoint reader on top of it must reject any malformed
// archive with ha2g::Error — never crash, hang or allocate without bound.
#include <zip.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "common/error.h"
#include "io/pickle.h"
#include "io/zip_reader.h"
#include "builders.h"
#include "seeds.h"

namespace {

using ha2g::craft::make_zip;

// A string literal with embedded NULs.
template <size_t N>
std::string lit(const char (&s)[N]) {
  return std::string(s, N - 1);
}

ha2g::fuzz::Seeds make_seeds() {
  // OrderedDict {'w': tensor (2, 3) over FloatStorage '0' of 6 floats}.
  const std::string pkl = lit("\x80\x02" "ccollections\nOrderedDict\nq\x00)Rq\x01(X\x01\x00\x00\x00w") +
                          lit("ctorch._utils\n_rebuild_tensor_v2\n((X\x07\x00\x00\x00storage") + lit("ctorch\nFloatStorage\n") +
                          lit("X\x01\x00\x00\x00" "0X\x03\x00\x00\x00" "cpuK\x06tQK\x00K\x02K\x03\x86K\x03K\x01\x86\x89h\x00)RtRu.");
  const std::string data(24, '\x01');
  ha2g::fuzz::Seeds s;
  s.push_back({"ckpt_stored.zip", make_zip({{"model/data.pkl", pkl}, {"model/data/0", data}, {"model/version", "3\n"}}, false)});
  s.push_back({"ckpt_deflate.zip", make_zip({{"x/data.pkl", pkl}, {"x/data/0", data}}, true)});
  s.push_back({"plain.zip", make_zip({{"a.txt", "hello"}, {"dir/b", std::string(100, 'b')}}, true)});
  // Hand-written structures: an entry inside another's data, and entries listed out of order.
  {
    using ha2g::craft::RawEntry;
    std::string inner = ha2g::craft::raw_zip({RawEntry{"b", 0, "BBBB"}});
    inner.resize(30 + 1 + 4);  // just b's local header and data
    s.push_back({"overlap.zip", ha2g::craft::raw_zip({RawEntry{"a", 0, inner}, RawEntry{"b", 0, "BBBB", 0, 0, 31}})});
    s.push_back({"reordered.zip", ha2g::craft::raw_zip({RawEntry{"a", 0, "AAAA"}, RawEntry{"b", 0, "BBBB"}}, {1, 0})});
  }
  return s;
}

}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The production limits: only the pickle's own budget bounds what a small archive may cost.
  const ha2g::ZipLimits zl;
  try {
    ha2g::ZipReader z = ha2g::ZipReader::from_memory(std::string(reinterpret_cast<const char*>(data), size), "fuzz.zip", zl);
    for (const auto& e : z.entries()) {
      try {
        (void)z.read(e);
      } catch (const ha2g::Error&) {
      }
    }
    ha2g::pickle::TorchLoadOptions o;
    o.zip = zl;
    (void)ha2g::pickle::load_torch_checkpoint(z, o);
  } catch (const ha2g::Error&) {
  }
  return 0;
}
