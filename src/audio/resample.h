// Sample-rate conversion: exact ports of resampy's kaiser_best (0.2.2 as librosa 0.8.1 used it, 0.4.2 as
// librosa 0.9.2 on Debian uses it) and libsoxr's high-quality mode, one-shot or streamed in blocks.
#pragma once
#include <cstdint>
#include <memory>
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

// Streaming resampling of mono float32: push() blocks of any size, get the output samples that no later
// input can change; finish() emits the rest and pads to librosa's length ceil(n · sr_out / sr_in)
// (fix_length). The concatenated output is bit-identical to resample() of the whole input, for every way
// of splitting it into blocks. Memory: the filter's reach of input (a few hundred samples), not the
// signal. Error on bad rates or (in finish) when no sample was pushed. Input must be finite (the callers
// check; see audio/stream.h).
class StreamResampler {
 public:
  StreamResampler(int sr_in, int sr_out, Resampler r = Resampler::kResampy022);
  ~StreamResampler();
  StreamResampler(const StreamResampler&) = delete;
  StreamResampler& operator=(const StreamResampler&) = delete;

  void push(const float* x, int64_t n, std::vector<float>& out);  // appends to `out`
  void finish(std::vector<float>& out);                           // appends to `out`; once
  int64_t samples_in() const;
  int64_t samples_out() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Resamples mono float32 `x` from `sr_in` to `sr_out` Hz. Length: ceil(n · sr_out / sr_in) as librosa's
// fix_length (zero padded or truncated). sr_in == sr_out returns x unchanged. Error on bad rates, empty
// input, or non-finite samples.
std::vector<float> resample(const float* x, int64_t n, int sr_in, int sr_out, Resampler r = Resampler::kResampy022);
inline std::vector<float> resample(const std::vector<float>& x, int sr_in, int sr_out,
                                   Resampler r = Resampler::kResampy022) {
  return resample(x.data(), int64_t(x.size()), sr_in, sr_out, r);
}

}  // namespace ha2g
