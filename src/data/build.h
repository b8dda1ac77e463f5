// Building a dataset from a folder of clips (DESIGN §10, §14): clip manifest, resampling to 15 fps,
// clip and window filters, 42-frame windows with stride 10, splits, vocabularies, statistics, log-mel.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "asr/options.h"
#include "data/filters.h"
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

struct BuildOptions {
  std::string skeleton;            // "" = from the first clip's joint count
  WindowGeometry geometry;
  WindowFilterOptions window_filter;
  ClipFilterOptions clip_filter;
  // Mean vectors for normalizing dir vecs and for the pose filter: "skeleton" = the published constants
  // (default; what published checkpoints expect), "dataset" = this dataset's training statistics.
  std::string normalize_with = "skeleton";
  bool audio_float16 = true;       // the published builder cast audio to float16 before the mel (and stores it)
  std::string resampler = "resampy";
  int64_t max_spec_mismatch = 5;   // clip skipped when its spectrogram and poses differ by more frames
  int split_modulus = 10, val_remainder = 8, test_remainder = 9;  // clip index within its video
  bool overwrite = false;
  bool progress = true;
  // Where window words come from: "file" (the manifest's words, published), "asr" (recognized from the
  // audio: the HA2G-ASR setting), "align" (the clip's transcript aligned to the audio).
  std::string words_from = "file";
  asr::AsrOptions asr;
  int64_t map_size_bytes = int64_t(1) << 36;
  std::string bvh_map;             // joint map for BVH keypoint files ("" = detected)
  std::string smplx_model;         // SMPL-X model for .npz keypoint files ("" = the built-in rest skeleton)
};

// Builds `out_dir` from `clips_dir`. Returns the build report (also stored in the metadata):
// counts of clips and windows per split and per rejection reason, and the filters applied.
nlohmann::json build_dataset(const std::string& clips_dir, const std::string& out_dir, const BuildOptions& opt);
// The same from clips listed in memory, with paths relative to `clips_dir` (e.g. a BEAT2 root; data/beat2.h).
nlohmann::json build_dataset(const std::vector<ClipSpec>& clips, const std::string& clips_dir, const std::string& out_dir,
                             const BuildOptions& opt);

// Pieces of the build, exposed for tests and tools.
// Number of windows of a K-frame clip: floor((K − window)/stride) + 1, 0 when K < window.
int64_t num_windows(int64_t n_frames, int64_t window, int64_t stride);
// Split of the clip with index `clip_index` within its video: 0 train, 1 val, 2 test.
int split_of_clip(int64_t clip_index, const BuildOptions& opt);
// The words overlapping [t0, t1) as the published get_words_in_time_range (sorted input).
std::vector<WindowRecord::Word> words_in_range(const std::vector<WindowRecord::Word>& words, double t0, double t1);
// Statistics accumulators (mean pose / dir vec over raw frames; angles over 34-frame windows).
class StatsAccumulator {
 public:
  explicit StatsAccumulator(const Skeleton& sk);
  void add_frames(const torch::Tensor& keypoints);  // (n, J, 3) raw frames; frames with non-finite values skipped
  void add_window(const torch::Tensor& keypoints);  // (34, J, 3) training window
  Statistics finish() const;  // Error when nothing was added

 private:
  const Skeleton& sk_;
  std::vector<double> pose_sum_, dir_sum_, a_sum_, a_sq_, a_change_;
  int64_t frames_ = 0, windows_ = 0, angle_frames_ = 0, change_n_ = 0;
};
// numpy.pad(x, (0, n), mode='symmetric')-style slice [start, start+len) of the last dim.
torch::Tensor slice_symmetric(const torch::Tensor& x, int64_t start, int64_t len);

}  // namespace ha2g::data
