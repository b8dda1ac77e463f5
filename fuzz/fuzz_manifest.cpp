// libFuzzer target: a dataset build's clip manifest (clips.jsonl) parses or fails with ha2g::Error, and the
// paths of what parses are resolved against a clips folder (paths_outside) without crashing.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "data/manifest.h"
#include "seeds.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  ha2g::fuzz::write_seeds_if_asked(
      {{"clips.jsonl",
        "{\"name\": \"c1\", \"audio\": \"c1.wav\", \"keypoints\": \"c1.npy\", \"fps\": 25, \"words\": \"c1.TextGrid\", "
        "\"video\": \"v\", \"speaker\": \"s\"}\n"
        "{\"name\": \"c2\", \"audio\": \"../elsewhere/c2.wav\", \"keypoints\": \"/abs/c2.npy\", \"fps\": 15, "
        "\"words\": [[\"hello\", 0.1, 0.4], [\"world\", 0.5, 0.9]]}\n\n"},
       {"transcripts.jsonl",  // --words-from asr|align: no words, a transcript file or text
        "{\"name\": \"c3\", \"audio\": \"c3.wav\", \"keypoints\": \"c3.npy\", \"fps\": 30, \"transcript\": \"c3.txt\"}\n"
        "{\"name\": \"c4\", \"audio\": \"c4.wav\", \"keypoints\": \"c4.npy\", \"fps\": 30, \"transcript\": \"hello world\"}\n"},
       {"bad.jsonl", "{\"name\": \"x\"}\nnot json\n"}});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto clips = ha2g::data::parse_manifest(std::string_view(reinterpret_cast<const char*>(data), size), "clips.jsonl");
    (void)ha2g::data::paths_outside(clips, "/tmp/ha2g_fuzz_clips");
  } catch (const ha2g::Error&) {
  }
  return 0;
}
