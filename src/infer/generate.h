// Gesture synthesis for speech of any length (DESIGN §8): the log-mel of the whole input once (global dB
// reference, float16 rounding, computed block by block so memory stays bounded), 34-frame chunks at a
// stride of 30 frames, seeds from the previous chunk, the 4-frame cross-fade, trimming to the audio.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "audio/features.h"
#include "model/config.h"
#include "model/ha2g_model.h"
#include "text/words.h"

namespace ha2g {

// librosa-compatible log-mel dB of the whole input, HA2G's feature: (n_mels, 1 + n/hop) float32 with
// ref = max over the whole input, floor max − top_db and (o.float16_output) float16 rounding. Identical to
// log_mel_db() but computed `block_frames` frames at a time, so an hour of audio needs no STFT of the
// whole signal in memory.
torch::Tensor log_mel_db_blockwise(const float* x, int64_t n, const MelOptions& o, int64_t block_frames = 2048);

// Chunk layout of DESIGN §8 for `n_samples` samples at `sample_rate`.
struct ChunkPlan {
  int64_t n_chunks = 0;
  int64_t total_frames = 0;    // 34 + 30·(n_chunks − 1): what the published code returns
  int64_t audio_frames = 0;    // ceil(duration · fps): frames that cover the audio (≥ 1)
  std::vector<int64_t> spec_start;  // per chunk, first spectrogram column of its 70-frame slice
};
// `spec_frames` = columns of the whole spectrogram; `bins_quirk` = the published start arithmetic.
ChunkPlan plan_chunks(int64_t n_samples, int sample_rate, int64_t spec_frames, int64_t n_mels, bool bins_quirk,
                      int64_t n_poses = 34, int64_t n_pre = 4, double fps = 15.0, int64_t slice_len = 70,
                      int hop = 512);

struct GenerateOptions {
  // Speaker (style) id into the model's speaker vocabulary; < 0 = random. With quirks.speaker0_random
  // (published) 0 also means random and a random draw is uniform over 0..n−1 like the published
  // randrange(n_speakers) (row 0 is untrained); otherwise 0 is a valid id and draws are over 1..n−1.
  int64_t speaker = -1;
  uint64_t seed = 0;              // random seed of eps and the random speaker
  torch::Tensor seed_poses;       // (≥ n_pre, pose_dim) normalized dir vecs of the first chunk; undefined = mean pose
  std::vector<Word> words;        // optional transcript with times (seconds); empty = PAD everywhere
  std::function<int64_t(const std::string&)> word_index;  // word → vocabulary index (UNK 3); null = PAD
  ModelQuirks quirks;             // which published behaviours to reproduce (default: the model's own)
  bool trim_to_audio = true;      // false: all 34 + 30(N−1) frames, as the published code returns
  // Given ε per chunk and level, (n_chunks, L, 1, z_size) (parity); undefined = drawn from `seed`
  // (or zeros when quirks.eps_in_eval is off).
  torch::Tensor eps;
  bool progress = false;
};

// Per-chunk view for parity checks and debugging.
struct ChunkTrace {
  int64_t index = 0, spec_start = 0;
  torch::Tensor text;        // (1, 34) int64 word slots
  const CascadeOutput* out = nullptr;  // pre_seq and raw outputs of every level
};

struct GenerateResult {
  torch::Tensor normalized;  // (T, pose_dim) normalized dir vecs on the CPU
  int64_t speaker = 0;       // the speaker id used
  ChunkPlan plan;
  double audio_seconds = 0, compute_seconds = 0;
};

// Generates from the whole-input log-mel `spec` (n_mels, T) of `n_samples` samples at `sample_rate`.
// The model must be in eval mode; runs on the model's device. `trace` (optional) sees every chunk.
GenerateResult generate_from_spectrogram(HA2GModel& model, const torch::Tensor& spec, int64_t n_samples,
                                         int sample_rate, const GenerateOptions& opt,
                                         const std::function<void(const ChunkTrace&)>& trace = {});

// From mono 16 kHz samples: pads input shorter than one chunk with silence, computes the spectrogram
// (float32 audio, as published inference) and generates.
GenerateResult generate_from_audio(HA2GModel& model, const std::vector<float>& samples_16k,
                                   const GenerateOptions& opt);

// Vocabulary lookup for GenerateOptions::word_index: index in `words` or UNK (3); PAD (0) without a vocabulary.
std::function<int64_t(const std::string&)> make_word_index(const std::vector<std::string>& words);

}  // namespace ha2g
