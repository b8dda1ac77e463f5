// Dataset store (DESIGN §10, §14): an LMDB environment holding one safetensors record per 42-frame
// training window (split sub-databases "train", "val", "test") and one metadata record ("meta").
// Records keep the published 42-frame windows (dir vecs, keypoints, 44800 audio samples, 86 mel frames);
// they are cropped to the model's 34 frames / 70 mel frames / 36267 samples when read as a Sample.
#pragma once
#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skeleton/skeleton.h"
#include "text/vocab.h"

namespace ha2g::data {

inline constexpr int kNumSplits = 3;
inline constexpr const char* kSplitNames[kNumSplits] = {"train", "val", "test"};
// "train" → 0, "val" → 1, "test" → 2; Error otherwise.
int split_index(const std::string& name);

// Sizes of the published windows.
struct WindowGeometry {
  int64_t n_poses = 34;            // model frames
  int64_t window_frames = 42;      // round_half_even(34 · 1.25): stored window
  int64_t stride = 10;             // subdivision stride (frames)
  double fps = 15.0;
  int64_t audio_samples = 36267;   // model audio (34/15 s at 16 kHz)
  int64_t window_audio = 44800;    // 42/15 s at 16 kHz
  int64_t spec_frames = 70;        // model spectrogram frames
  int64_t window_spec = 86;        // round_half_even(86.5)
  int64_t n_mels = 128;
  int sample_rate = 16000;
};

// Dataset statistics (DESIGN §14): means over the raw frames of the training clips; angle statistics over
// the 34-frame training windows.
struct Statistics {
  std::vector<double> mean_pose;     // 3·J
  std::vector<double> mean_dir_vec;  // 3·B
  std::vector<double> avg_angle, var_angle, change_angle;  // per angle pair
  int64_t n_frames = 0, n_windows = 0;                     // how many went into them
};

// The metadata record.
struct DatasetMeta {
  std::string format = "ha2g-dataset";
  int version = 1;
  std::string skeleton = "ted_expressive";
  WindowGeometry geometry;
  // Mean vectors the stored dir vecs were normalized with / the pose filter compared against
  // (the published constants by default, or the statistics — see BuildOptions::normalize_with).
  std::vector<double> norm_mean_dir_vec, norm_mean_pose;
  Statistics stats;          // computed from this dataset's training split
  Vocab words{Vocab::Kind::kWords};
  Vocab speakers{Vocab::Kind::kSpeakers};
  std::array<int64_t, kNumSplits> split_sizes{0, 0, 0};
  nlohmann::json build_report;  // clip/window counts, rejections per reason, options used
};

// One stored window (42 frames), as written by the builder.
struct WindowRecord {
  torch::Tensor dir_vec;    // (42, 3B) float32, normalized (d − norm_mean_dir_vec)
  torch::Tensor keypoints;  // (42, J, 3) float32, raw keypoints at 15 fps
  torch::Tensor audio;      // (44800,) float16 (or float32), 16 kHz
  torch::Tensor mel;        // (128, 86) float16 log-mel dB
  torch::Tensor word_slots; // (34,) int64 slots with the dataset vocabulary
  int64_t speaker = 0;      // index in DatasetMeta::speakers
  std::string vid, clip;    // video id, clip name
  int64_t clip_index = 0;   // index of the clip within its video
  int64_t start_frame = 0, end_frame = 0;  // within the clip (15 fps)
  double start_time = 0, end_time = 0;     // seconds, absolute (clip start + frame / fps)
  struct Word {
    std::string text;
    double start, end;
  };
  std::vector<Word> words;  // the words overlapping the 42-frame window (raw, for re-indexing)
};

// Serialization of one record (safetensors blob). parse validates names, dtypes, shapes against `g` and
// the skeleton, finiteness and the metadata fields; Error naming `where`.
std::string serialize_record(const WindowRecord& r);
WindowRecord parse_record(std::string_view bytes, const WindowGeometry& g, const Skeleton& sk,
                          const std::string& where);
std::string serialize_meta(const DatasetMeta& m);
DatasetMeta parse_meta(std::string_view bytes, const std::string& where);

// A model-ready sample: the 34-frame crop of a record (published loader: first 34 frames, first 70 mel
// frames, audio cut/padded symmetric to 36267 samples, word slots from the 42-frame word list).
struct Sample {
  torch::Tensor poses;      // (34, 3B) float32 normalized dir vecs
  torch::Tensor keypoints;  // (34, J, 3) float32
  torch::Tensor mel;        // (128, 70) float32
  torch::Tensor audio;      // (36267,) float32
  torch::Tensor words;      // (34,) int64
  int64_t speaker = 0;
  std::string vid;
  double start_time = 0, end_time = 0;  // end of the 34-frame crop
};
// Crops a record; when `vocab` is given the word slots are recomputed with it (e.g. a checkpoint's).
Sample crop_record(const WindowRecord& r, const WindowGeometry& g, const Vocab* vocab = nullptr);

// The training word slots of a window (DESIGN §5): n_poses slots over the 34-frame crop of the 42-frame
// window, indexed with `vocab` (the published extend_word_seq arithmetic).
torch::Tensor window_word_slots(const WindowRecord& r, const WindowGeometry& g, const Vocab& vocab);
// End time of a window's 34-frame crop: start + (end − start)·n_poses/window_frames.
double window_crop_end(const WindowRecord& r, const WindowGeometry& g);

// Read access to a built dataset. Thread-safe: get() may be called from several threads at once.
class Dataset {
 public:
  // Opens DIR read-only (memory mapped); validates the metadata record. Error naming DIR otherwise.
  static std::shared_ptr<const Dataset> open(const std::string& dir);
  ~Dataset();

  const DatasetMeta& meta() const { return meta_; }
  const Skeleton& skeleton() const { return *sk_; }
  const std::string& dir() const { return dir_; }
  int64_t size(int split) const { return meta_.split_sizes.at(size_t(split)); }
  int64_t size(const std::string& split) const { return size(split_index(split)); }
  // The i-th record of a split (validated); Error naming the dataset, split and index when corrupt.
  WindowRecord record(int split, int64_t i) const;
  Sample sample(int split, int64_t i, const Vocab* vocab = nullptr) const;

 private:
  Dataset() = default;
  struct Env;
  std::unique_ptr<Env> env_;
  std::string dir_;
  DatasetMeta meta_;
  const Skeleton* sk_ = nullptr;
};

// Writes a dataset: records are appended per split, the metadata record last (commit makes it valid).
class DatasetWriter {
 public:
  // Creates DIR (must be empty or absent unless overwrite). map_size_bytes: LMDB map size upper bound.
  DatasetWriter(const std::string& dir, bool overwrite, int64_t map_size_bytes = int64_t(1) << 36);
  ~DatasetWriter();
  void add(int split, const WindowRecord& r);
  int64_t count(int split) const { return counts_.at(size_t(split)); }
  // Stores the metadata (split sizes filled in) and commits; the dataset is readable only afterwards.
  void finish(DatasetMeta meta);

 private:
  void flush();
  struct Env;
  std::unique_ptr<Env> env_;
  std::string dir_;
  std::array<int64_t, kNumSplits> counts_{0, 0, 0};
  std::vector<std::pair<int, std::string>> pending_;
  size_t pending_bytes_ = 0;
};

}  // namespace ha2g::data
