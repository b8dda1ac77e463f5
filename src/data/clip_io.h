// The builder's view of the audio and text front-ends: a clip's audio at 16 kHz, its whole-clip log-mel
// (float16 dB, as the published builder stored it) and its word timings from a TextGrid/JSON/TSV file.
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

#include "audio/resample.h"
#include "data/store.h"

namespace ha2g::data {

// Mono float32 at `sample_rate` (downmix by mean, resampled with `r`); when `float16` the samples are
// rounded to float16 precision (the published builder's audio path). Error naming the file.
std::vector<float> load_clip_audio(const std::string& path, int sample_rate, Resampler r, bool float16);

// Log-mel dB (n_mels, 1 + n/512) of the whole clip with the published front-end, rounded to float16.
torch::Tensor clip_log_mel(const std::vector<float>& audio16k, int sample_rate, int64_t n_mels);

// Words of a TextGrid ("words" tier), JSON or TSV file, normalized as the dataset words; silences dropped.
std::vector<WindowRecord::Word> load_words_file(const std::string& path);
// Lower-cases and normalizes one word as the dataset did.
std::string normalize_word(const std::string& w);

}  // namespace ha2g::data
