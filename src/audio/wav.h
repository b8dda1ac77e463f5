// WAV (and anything else libsndfile reads) in and out: native-rate float32 samples, downmix, atomic writes.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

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

// What a decoded file may hold. A few MB of FLAC/OGG can declare hours of audio (GBs of float32), so the
// duration and channels are checked against the header before anything is decoded, and again as blocks
// arrive. Samples are float in [-1, 1] when scaled from PCM; IEEE float files may hold any value, but
// magnitudes far beyond that overflow the power spectrum (inf, then NaN features), so they are refused.
struct AudioLimits {
  double max_seconds = 4 * 3600;       // longer audio is refused
  int max_channels = 64;
  float max_abs_sample = 1e6f;         // |sample| above this is refused (an unscaled int32 would be 2^31)
};

// Decodes `path` with libsndfile. Error naming the file when it is missing, not audio, truncated,
// has 0 samples, an absurd rate, NaN/infinite samples, more than `max_frames` frames, or is beyond `limits`.
Audio load_audio(const std::string& path, int64_t max_frames = int64_t(1) << 32, const AudioLimits& limits = {});

// Same for an in-memory file image (used by tests and the fuzz target); `source` names it in errors.
Audio decode_audio(const std::string& bytes, const std::string& source, int64_t max_frames = int64_t(1) << 28,
                   const AudioLimits& limits = {});

// Mono by the mean over channels, in float32 as librosa.to_mono does (channel 0 + channel 1 + ...
// accumulated in float32, then divided by the channel count in float32).
std::vector<float> downmix_mean(const Audio& a);

enum class WavEncoding { kPcm16, kFloat32 };

// Writes mono or interleaved audio as WAV, atomically (temp file + rename). PCM16 clips to [-1, 1].
void write_wav(const std::string& path, const float* samples, int64_t frames, int sample_rate, int channels = 1,
               WavEncoding encoding = WavEncoding::kPcm16);
inline void write_wav(const std::string& path, const std::vector<float>& mono, int sample_rate,
                      WavEncoding encoding = WavEncoding::kPcm16) {
  write_wav(path, mono.data(), int64_t(mono.size()), sample_rate, 1, encoding);
}

}  // namespace ha2g
