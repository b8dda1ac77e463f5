// The clip manifest `clips.jsonl` of a dataset build: one JSON object per line naming a clip's audio,
// keypoints and words. A parser of outside files (fuzzed), kept apart from the builder.
#pragma once
#include <string>
#include <string_view>
#include <vector>

#include "data/store.h"

namespace ha2g::data {

// One clip of the manifest `clips.jsonl` (one JSON object per line; see docs/datasets.md):
//   {"name": "talk7_003", "audio": "talk7_003.wav", "keypoints": "talk7_003.npy", "fps": 25,
//    "words": "talk7_003.TextGrid", "video": "talk7", "speaker": "talk7"}
// Paths are relative to the manifest's folder. "words" may also be an inline array [[word, start, end], …].
// "transcript" (a text file of the folder, or the text itself) is what --words-from align aligns; with
// --words-from asr|align "words" may be absent.
// "video" defaults to the name, "speaker" to the video. "keypoints" may be a BVH or SMPL-X .npz (by
// extension; motion/convert.h), whose own frame rate is used unless "fps" is given. "split" (train, val,
// test) overrides the published rule by clip index.
struct ClipSpec {
  std::string name, audio, keypoints, words_file, video, speaker, transcript, split;
  double fps = 0;  // 0 = the motion file's own rate
  bool inline_words = false;
  std::vector<WindowRecord::Word> words;  // when inline
  int64_t line = 0;                       // manifest line, for messages
  bool has_words() const { return inline_words || !words_file.empty(); }
};

// Reads and validates `<dir>/clips.jsonl` (unique names, required fields, positive fps).
std::vector<ClipSpec> read_manifest(const std::string& dir);
// Writes a manifest (atomically); used by the synthetic corpus and tests.
void write_manifest(const std::string& dir, const std::vector<ClipSpec>& clips);

// Parses the text of a manifest (`source` names it in errors; paths are kept as written).
std::vector<ClipSpec> parse_manifest(std::string_view text, const std::string& source);

// The files a clip names that resolve outside `dir` (absolute paths, "..", symlinks leading out), as
// "clip: path" strings; `dir` itself is resolved first.
std::vector<std::string> paths_outside(const std::vector<ClipSpec>& clips, const std::string& dir);

}  // namespace ha2g::data
