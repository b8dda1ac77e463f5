// WAV (and anything else libsndfile reads) in and out: native-rate float32 samples, downmix, atomic writes.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "audio/stream.h"

namespace ha2g {

// Audio at its native rate, interleaved float32 in [-1, 1] (PCM is scaled as libsndfile/soundfile do:
// int16 / 32768, int24 / 2^23, ...; IEEE float is taken as is).
struct Audio {
  std::vector<float> samples;  // frames × channels, interleaved
  int sample_rate = 0;
  int channels = 0;
  int64_t frames() const { return channels > 0 ? int64_t(samples.size()) / channels : 0; }
  double duration_s() const { return sample_rate > 0 ? double(frames()) / sample_rate : 0.0; }
};

// Decodes all of `path` with libsndfile, at its native rate and channels, into memory (for 16 kHz mono
// use the streaming AudioReader of audio/stream.h, which keeps only blocks). Error naming the file when
// it is missing, not audio, truncated, has 0 samples, breaks `limits`, or holds more than
// `max_samples` samples (frames × channels) in all.
Audio load_audio(const std::string& path, const AudioLimits& limits = {}, int64_t max_samples = int64_t(1) << 30);

// Same for an in-memory file image (used by tests and the fuzz target); `source` names it in errors.
Audio decode_audio(const std::string& bytes, const std::string& source, const AudioLimits& limits = {},
                   int64_t max_samples = int64_t(1) << 28);

// Mono by the mean over channels, in float32 as librosa.to_mono does (channel 0 + channel 1 + ...
// accumulated in float32, then divided by the channel count in float32).
std::vector<float> downmix_mean(const Audio& a);
// The same on `frames` interleaved frames of `channels` samples, into `out` (frames floats).
void downmix_mean(const float* interleaved, int64_t frames, int channels, float* out);

enum class WavEncoding { kPcm16, kFloat32 };

// Writes mono or interleaved audio as WAV, atomically (temp file + rename). PCM16 clips to [-1, 1].
void write_wav(const std::string& path, const float* samples, int64_t frames, int sample_rate, int channels = 1,
               WavEncoding encoding = WavEncoding::kPcm16);
inline void write_wav(const std::string& path, const std::vector<float>& mono, int sample_rate,
                      WavEncoding encoding = WavEncoding::kPcm16) {
  write_wav(path, mono.data(), int64_t(mono.size()), sample_rate, 1, encoding);
}

}  // namespace ha2g
