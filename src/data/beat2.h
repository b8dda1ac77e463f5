// BEAT2 as it is distributed (beat_english_v2.0.0/): smplxflame_30/*.npz (SMPL-X motion at 30 fps),
// wave16k/*.wav, textgrid/*.TextGrid and train_test_split.csv (id,type) — listed as clips for the builder.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "data/build.h"

namespace ha2g::data {

struct Beat2Options {
  std::vector<int> speakers;  // speaker numbers (the "2" of 2_scott_0_1_1); empty = all
  int64_t max_clips = 0;      // at most this many clips per split (0 = all), in the CSV's order
  bool additional = false;    // also take the "additional" takes, as training clips
};

struct Beat2Listing {
  std::vector<ClipSpec> clips;  // paths relative to the root; splits from the CSV
  nlohmann::json report;        // counts per split, skipped takes and why
};

// Lists the takes of a BEAT2 root. Error naming the root when it is not laid out like BEAT2.
Beat2Listing beat2_clips(const std::string& root, const Beat2Options& opt);
// "2,4" → {2, 4}; Error on anything else.
std::vector<int> parse_speaker_list(const std::string& s);

}  // namespace ha2g::data
