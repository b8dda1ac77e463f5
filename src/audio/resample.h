// Sample-rate conversion: exact ports of resampy's kaiser_best (0.2.2 as librosa 0.8.1 used it, 0.4.2 as
// librosa 0.9.2 on Debian uses it) and libsoxr's high-quality mode.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace ha2g {

enum class Resampler {
  kResampy022,  // resampy 0.2.2 kaiser_best + librosa 0.8.1 fix_length (default: the published data)
  kResampy042,  // resampy 0.4.2 kaiser_best + librosa 0.9.2 fix_length
  kSoxrHQ,      // libsoxr SOXR_HQ (fast, not bit-compatible with librosa)
};

// "resampy", "resampy-0.2.2", "resampy-0.4.2", "soxr_hq" → Resampler; Error naming `where` otherwise.
Resampler parse_resampler(const std::string& name, const std::string& where = "resampler");
std::string resampler_name(Resampler r);

// A resampy windowed-sinc table: the right half of the filter, `precision` entries per zero crossing.
struct SincFilter {
  std::vector<double> half_window;  // num_zeros · precision + 1 entries
  int precision = 0;                // entries per zero crossing (512 for 0.2.2, 8192 for 0.4.2)
};

// Computed from resampy's formula (rolloff · sinc(rolloff · j/P) · kaiser right half, Kaiser via a
// Bessel I0 series in extended precision); cached after the first call. Thread-safe.
const SincFilter& resampy_filter(Resampler r);

// Resamples mono float32 `x` from `sr_in` to `sr_out` Hz. Length: ceil(n · sr_out / sr_in) as librosa's
// fix_length (zero padded or truncated). sr_in == sr_out returns x unchanged. Error on bad rates, empty
// input, or non-finite samples.
std::vector<float> resample(const float* x, int64_t n, int sr_in, int sr_out, Resampler r = Resampler::kResampy022);
inline std::vector<float> resample(const std::vector<float>& x, int sr_in, int sr_out,
                                   Resampler r = Resampler::kResampy022) {
  return resample(x.data(), int64_t(x.size()), sr_in, sr_out, r);
}

}  // namespace ha2g

namespace ha2g {
// librosa.load(path, sr=target, mono=True): decode, downmix by the mean, resample. Error naming the file
// (also when it has more than `max_frames` frames at its own rate: checked while decoding).
std::vector<float> load_audio_16k(const std::string& path, Resampler r = Resampler::kResampy022,
                                  int target_rate = 16000, int64_t max_frames = int64_t(1) << 32);
}  // namespace ha2g
