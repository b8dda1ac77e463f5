// Building a dataset from a folder of clips (DESIGN §10, §14): clip manifest, resampling to 15 fps,
// clip and window filters, 42-frame windows with stride 10, splits, vocabularies, statistics, log-mel.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "asr/options.h"
#include "data/filters.h"
#include "data/manifest.h"
#include "data/store.h"

namespace ha2g::data {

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
  // Manifest paths that leave the clips folder (absolute, "..", or a symlink out) are used and listed in
  // the build report; true refuses them instead.
  bool clips_root_only = false;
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
