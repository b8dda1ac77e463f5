// Long-audio gesture synthesis with a baseline (the published synthesize.py generate_gestures): the chunk
// layout, seeds, cross-fade and trimming of HA2G (run_chunk_loop), each kind fed its own inputs per chunk.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "baselines/baseline_model.h"
#include "infer/generate.h"

namespace ha2g {

// The chunk layout of a baseline: HA2G's ChunkGeometry plus the published per-chunk input sizes.
struct BaselineChunkSizes {
  int64_t audio_samples = 0;  // int(unit_time · rate): the waveform slice (zero-padded at the end)
  int64_t spec_frames = 0;    // round(unit_time · rate / hop): the log-mel slice of Speech2Gesture
};
BaselineChunkSizes baseline_chunk_sizes(const ChunkGeometry& g);

// The published seq2seq-only smoothing after generation: for every chunk i, the frames
// [n_pre + i·(n_poses − n_pre) − n_pre, + 3·n_pre) of `out` (T, P) are replaced by their least-squares cubic
// in the frame index (numpy.polyfit(x, y, 3), per dimension). Applied as each chunk completes (the frames it
// touches are then final), so streamed frames equal the result.
void seq2seq_smooth_chunk(torch::Tensor& out, int64_t chunk, int64_t n_poses, int64_t n_pre);

// Generates with `model` (eval mode) from mono 16 kHz samples: what generate_from_audio does for HA2G
// (same options, chunk plan, speaker draw, seeds, cross-fade, streaming, trimming). Per chunk: Seq2Seq gets
// [SOS, every word of the chunk's time range, EOS]; Speech2Gesture the log-mel slice at the plan's start
// (past the end padded with the spectrogram's floor); Joint Embedding and Trimodal the waveform slice at
// floor(start_time / duration · samples) and the word slots; Trimodal the speaker. ε drawn from opt.seed.
GenerateResult generate_baseline_from_audio(BaselineModel& model, const std::vector<float>& samples_16k,
                                            const GenerateOptions& opt);

}  // namespace ha2g
