// libFuzzer target: one dataset record or the metadata record (safetensors blobs from an LMDB value)
// parses and validates against the geometry and skeleton, or fails with ha2g::Error; what passes is cropped
// to a model sample. The first byte picks: record (TED-Expressive / TED Gesture) or metadata.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "data/store.h"
#include "seeds.h"
#include "small_dataset.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  const auto g = ha2g::craft::small_geometry();
  ha2g::fuzz::Seeds s;
  for (int k = 0; k < 2; ++k) {
    const ha2g::Skeleton& sk = ha2g::skeleton_by_name(k ? "ted_gesture" : "ted_expressive");
    ha2g::Vocab words;
    words.add("hello");
    words.add("world");
    s.push_back({std::string("record_") + sk.name, std::string(1, char(k)) +
                                                      ha2g::data::serialize_record(ha2g::craft::small_record(g, sk, 3, words))});
  }
  const ha2g::Skeleton& sk = ha2g::skeleton_by_name("ted_expressive");
  ha2g::data::DatasetMeta m = ha2g::craft::small_meta(sk);
  m.words.add("hello");
  m.speakers.add("s");
  m.build_report = {{"clips", {{"total", 1}}}};
  s.push_back({"meta", std::string(1, char(2)) + ha2g::data::serialize_meta(m)});
  return s;
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const int mode = data[0] % 3;
    if (mode == 2) {
      (void)ha2g::data::parse_meta(bytes, "fuzz meta");
    } else {
      const auto g = ha2g::craft::small_geometry();
      const ha2g::Skeleton& sk = ha2g::skeleton_by_name(mode ? "ted_gesture" : "ted_expressive");
      auto r = ha2g::data::parse_record(bytes, g, sk, "fuzz record");
      ha2g::Vocab words;
      words.add("hello");
      (void)ha2g::data::crop_record(r, g, &words);
    }
  } catch (const ha2g::Error&) {
  }
  return 0;
}
