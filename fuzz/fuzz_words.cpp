// libFuzzer target: word-timing files (TextGrid long/short, JSON, TSV) parse or fail with ha2g::Error.
// The first byte picks the reader (auto-detect / TextGrid / JSON / TSV); the rest is the file content.
// Whatever parses is written back as JSON and TSV and must read back as the same number of words.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/error.h"
#include "seeds.h"
#include "text/words.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  const std::string long_tg =
      "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 2.5\ntiers? <exists>\nsize = 2\n"
      "item []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"words\"\n        xmin = 0\n"
      "        xmax = 2.5\n        intervals: size = 3\n        intervals [1]:\n            xmin = 0\n"
      "            xmax = 0.4\n            text = \"\"\n        intervals [2]:\n            xmin = 0.4\n"
      "            xmax = 1.1\n            text = \"Hello,\"\n        intervals [3]:\n            xmin = 1.1\n"
      "            xmax = 2.5\n            text = \"\"\"world\"\"\"\n    item [2]:\n        class = \"TextTier\"\n"
      "        name = \"beats\"\n        xmin = 0\n        xmax = 2.5\n        points: size = 1\n"
      "        points [1]:\n            number = 1.0\n            mark = \"b\"\n";
  const std::string short_tg =
      "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n1.5\n<exists>\n1\n\"IntervalTier\"\n\"word\"\n"
      "0\n1.5\n2\n0\n0.7\n\"Don't\"\n0.7\n1.5\n\"café\"\n";
  return {{"long.TextGrid", std::string(1, char(1)) + long_tg},
          {"short.TextGrid", std::string(1, char(0)) + short_tg},
          {"array.json", std::string(1, char(2)) + "[{\"word\": \"hi\", \"start\": 0.1, \"end\": 0.3}]"},
          {"object.json", std::string(1, char(0)) +
                              "{\"words\": [{\"word\": \"a\", \"start\": 0, \"end\": 0.2}, "
                              "{\"word\": \"b\", \"case\": \"not-found-in-audio\"}]}"},
          {"header.tsv", std::string(1, char(3)) + "start\tend\tword\n0.0\t0.5\thello\n0.5\t0.9\tworld\n"},
          {"plain.tsv", std::string(1, char(0)) + "0\t0.25\tone\n0.25\t0.5\ttwo\n"}};
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  ha2g::WordReadOptions o;
  o.format = static_cast<ha2g::WordFormat>(data[0] % 4);
  std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    std::vector<ha2g::Word> w = ha2g::parse_words(text, "fuzz", o);
    (void)ha2g::frame_word_slots(w, [](const std::string& s) { return int64_t(s.size()); }, 0.0, 34.0 / 15, 34, 1.0 / 15);
    for (ha2g::WordFormat f : {ha2g::WordFormat::kJson, ha2g::WordFormat::kTsv}) {
      ha2g::WordWriteOptions wo;
      wo.format = f;
      ha2g::WordReadOptions ro;
      ro.format = f;
      if (ha2g::parse_words(ha2g::format_words(w, wo), "roundtrip", ro).size() != w.size()) __builtin_trap();
    }
    ha2g::WordWriteOptions tg;
    tg.format = ha2g::WordFormat::kTextGrid;
    (void)ha2g::parse_words(ha2g::format_words(w, tg), "roundtrip.TextGrid", {});
  } catch (const ha2g::Error&) {
  }
  (void)ha2g::normalize_string(text);
  return 0;
}
