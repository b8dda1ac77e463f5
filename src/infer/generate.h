// Gesture synthesis for speech of any length (DESIGN §8): the log-mel of the whole input once (global dB
// reference, float16 rounding, computed block by block so memory stays bounded), 34-frame chunks at a
// stride of 30 frames, seeds from the previous chunk, the 4-frame cross-fade, trimming to the audio.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "audio/features.h"
#include "model/config.h"
#include "model/ha2g_model.h"
#include "text/words.h"

namespace ha2g {

// The numbers of the chunk layout, from the model config and its audio front-end (never literals).
struct ChunkGeometry {
  int64_t n_poses = 0;         // frames per chunk (config n_poses)
  int64_t n_pre = 0;           // seed frames, the overlap of consecutive chunks (config n_pre_poses)
  double fps = 0;              // config motion_resampling_framerate
  int sample_rate = 0;         // of the spectrogram's audio (MelOptions)
  int hop = 0;                 // spectrogram hop (MelOptions)
  int64_t n_mels = 0;          // the published slice-start quirk divides by this (config n_mels)
  int64_t slice_frames = 0;    // spectrogram columns per chunk (config spec_frames)
  double unit_time() const { return double(n_poses) / fps; }              // chunk length (s)
  double stride_time() const { return double(n_poses - n_pre) / fps; }    // chunk stride (s)
};
ChunkGeometry chunk_geometry(const ModelConfig& cfg, const MelOptions& mel);
// The model's audio front-end: MelOptions with the config's mel bands and the dataset's float16 rounding.
MelOptions model_mel_options(const ModelConfig& cfg);

// Chunk layout of DESIGN §8 for `n_samples` samples.
struct ChunkPlan {
  int64_t n_chunks = 0;
  int64_t total_frames = 0;    // n_poses + (n_poses − n_pre)·(n_chunks − 1): what the published code returns
  int64_t audio_frames = 0;    // ceil(duration · fps): frames that cover the audio (≥ 1)
  std::vector<int64_t> spec_start;  // per chunk, first spectrogram column of its slice
};
// `bins_quirk` = the published start arithmetic (divides by the mel-bin count instead of the frame count).
ChunkPlan plan_chunks(int64_t n_samples, const ChunkGeometry& g, bool bins_quirk);

// The published inference word slots of chunk i (DESIGN §5): t0 = i·stride_time, t_end = t0 + unit_time,
// frame duration (t_end − t0)/n_poses, each step in float64 exactly as written (not 1/fps).
std::vector<int64_t> chunk_word_slots(const std::vector<Word>& words,
                                      const std::function<int64_t(const std::string&)>& index_of, int64_t chunk,
                                      const ChunkGeometry& g);

// Frames that are final, handed over as soon as the chunk that completes them is generated (streaming).
// A chunk's last n_pre (4) frames are not final when it is generated: the next chunk cross-fades them, so
// chunk i (of N) delivers frames [30·i, 30·i + 30) and the last chunk everything up to the end. Blocks come
// in order, without gaps or overlap; concatenated they equal GenerateResult::normalized exactly (trimmed
// the same way), so a client can play them while the rest is generated.
struct FrameBlock {
  int64_t first = 0;          // index of the block's first frame in the whole output
  torch::Tensor normalized;   // (n, pose_dim) CPU float32, n ≥ 1; the same values as the final result
  int64_t chunk = 0;          // the chunk whose generation completed these frames (0-based)
  int64_t n_chunks = 0;
  int64_t total_frames = 0;   // frames of the whole output (after trimming)
  int64_t speaker = 0;        // the speaker id in use (after a random draw)
};
// Called on the generating thread between chunks. May throw to abandon the generation (e.g. the client
// of a stream has gone away): the exception propagates out of generate_*() and no result is returned.
using FrameCallback = std::function<void(const FrameBlock&)>;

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
  FrameCallback on_frames;        // optional: final frames per chunk as they are generated (FrameBlock)
  // false: the whole output is not kept (GenerateResult::normalized stays undefined; needs on_frames, which
  // then is the only way the frames come out), so memory does not grow with the length of the input.
  bool keep_output = true;
};

// Per-chunk view for parity checks and debugging.
struct ChunkTrace {
  int64_t index = 0, spec_start = 0;
  torch::Tensor text;        // (1, 34) int64 word slots
  const CascadeOutput* out = nullptr;  // pre_seq and raw outputs of every level
};

struct GenerateResult {
  torch::Tensor normalized;  // (T, pose_dim) normalized dir vecs on the CPU; undefined without keep_output
  int64_t n_frames = 0;      // T
  int64_t speaker = 0;       // the speaker id used
  ChunkPlan plan;
  double audio_seconds = 0, compute_seconds = 0;
};

// Generates from the whole-input log-mel `spec` (n_mels, T) float32 or float16 of `n_samples` samples at
// `sample_rate`.
// The model must be in eval mode; runs on the model's device. `trace` (optional) sees every chunk.
GenerateResult generate_from_spectrogram(HA2GModel& model, const torch::Tensor& spec, int64_t n_samples,
                                         int sample_rate, const GenerateOptions& opt,
                                         const std::function<void(const ChunkTrace&)>& trace = {});

// From mono 16 kHz samples: pads input shorter than one chunk with silence, computes the spectrogram
// (float32 audio, as published inference; spooled to a scratch file, LogMelSpool) and generates.
GenerateResult generate_from_audio(HA2GModel& model, const std::vector<float>& samples_16k,
                                   const GenerateOptions& opt);

// The same from a stream of mono 16 kHz samples (e.g. AudioReader::read): the log-mel is computed block
// by block as the samples arrive into a LogMelSpool (a scratch file), so memory holds neither the signal
// (230 MB per hour) nor the spectrogram; with keep_output off nothing grows with the input. Identical to
// generate_from_audio on all the samples; input shorter than one chunk is read whole and padded as there.
GenerateResult generate_from_stream(HA2GModel& model, const SampleSource& read, const GenerateOptions& opt);

// The chunk loop shared by HA2G and the baselines (one implementation of the seeds, the cross-fade, the
// streamed FrameBlocks and the trimming): `forward(chunk, seed)` generates chunk `chunk` (0-based, in
// order) from its seed poses (1, n_pre, P) CPU float32 (the first chunk's: opt.seed_poses or zeros, the
// others': the previous chunk's last n_pre raw frames) and returns its (n_poses, P) frames. `after_chunk`
// (optional) sees the whole (total_frames, P) output once chunk `chunk` is in it, before its frames are
// handed to opt.on_frames; it may change frames from chunk·(n_poses − n_pre) on only (the earlier ones are
// final). Runs under InferenceMode; returns the output trimmed as opt.trim_to_audio says.
struct ChunkLoop {
  int64_t n_poses = 0, n_pre = 0, pose_dim = 0;
  std::function<torch::Tensor(int64_t chunk, const torch::Tensor& seed)> forward;
  std::function<void(torch::Tensor& result, int64_t chunk)> after_chunk;
};
torch::Tensor run_chunk_loop(const ChunkPlan& plan, const ChunkLoop& loop, int64_t speaker, const GenerateOptions& opt);

// The speaker of a generation: opt.speaker, or a draw from `rng` when it asks for a random one (see
// GenerateOptions::speaker); Error when out of range for `n_speakers` rows.
int64_t resolve_generation_speaker(const GenerateOptions& opt, int64_t n_speakers, std::mt19937_64& rng);

// From mono samples at the models' 16 kHz: pads input shorter than one chunk with silence (34/15 s → 36266
// samples: still one chunk by the published count, and its spectrogram has a slice's frames), runs
// `run(samples, n, opt')` on the (padded) input, then trims the result and opt.on_frames' blocks to the real
// length. What generate_from_audio does for HA2G and generate_baseline_from_audio for the baselines.
using PaddedGenerate = std::function<GenerateResult(const float* samples, int64_t n, const GenerateOptions& o)>;
GenerateResult generate_padded(const ModelConfig& cfg, const std::vector<float>& samples_16k, const GenerateOptions& opt,
                               const PaddedGenerate& run);

// Vocabulary lookup for GenerateOptions::word_index: index in `words` or UNK (3); PAD (0) without a vocabulary.
std::function<int64_t(const std::string&)> make_word_index(const std::vector<std::string>& words);

}  // namespace ha2g
