// librosa 0.8.1 / 0.9.2 spectral features re-implemented step by step (see ALGORITHMS.md §3–§7 of the
// parity fixtures): every float32 rounding happens where numpy's does, so results match to a few ulps.
#include "audio/features.h"

#include <ATen/Parallel.h>
#include <c10/util/Half.h>
#include <sys/mman.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <functional>
#include <limits>
#include <mutex>
#include <tuple>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

// numpy.linspace(start, stop, num) with endpoint: i·step + start, last entry exactly `stop`.
std::vector<double> linspace(double start, double stop, int num) {
  std::vector<double> y(size_t(std::max(num, 0)));
  if (num == 1) y[0] = start;
  if (num <= 1) return y;
  const double step = (stop - start) / double(num - 1);
  for (int i = 0; i < num; ++i) y[size_t(i)] = double(i) * step + start;
  y[size_t(num - 1)] = stop;
  return y;
}

// Slaney mel-scale constants as librosa spells them.
constexpr double kFSp = 200.0 / 3;
constexpr double kMinLogHz = 1000.0;
const double kMinLogMel = (kMinLogHz - 0.0) / kFSp;
const double kLogStep = std::log(6.4) / 27.0;

// float32 log10 of the power values. The references used numpy's AVX512 kernel; a correctly rounded
// log10 (double, then rounded) is within an ulp of it, which the tolerances allow for.
inline float log10_f32(float a) { return float(std::log10(double(a))); }

// |z| of a complex64 value as numpy 1.24 computes it on AVX512 CPUs (the fixtures' machine):
// big · sqrtf(fmaf(r, r, 1)) with r = small / big.
inline float abs_c64(float re, float im) {
  float a = std::fabs(re), b = std::fabs(im);
  float big = std::max(a, b), small = std::min(a, b);
  if (big == 0.0f) return 0.0f;
  float r = small / big;
  return big * std::sqrt(std::fma(r, r, 1.0f));
}

// Index into the centred signal: numpy 'reflect' (mirror without repeating the edge; periodic with
// period 2(n−1) when the pad exceeds the signal) or zeros (−1 = a zero sample).
inline int64_t padded_index(int64_t q, int64_t n, PadMode pad) {
  if (q >= 0 && q < n) return q;
  if (pad == PadMode::kZeros) return -1;
  if (n == 1) return 0;
  const int64_t period = 2 * (n - 1);
  int64_t m = q % period;
  if (m < 0) m += period;
  return m >= n ? period - m : m;
}

void check_signal(const float* x, int64_t n, const char* what) {
  require(n > 0, what, "no audio samples");
  require(n < (int64_t(1) << 40), what, "input too long");
  for (int64_t i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) fail(what, "audio contains NaN or infinite samples");
}

// |STFT|² frame-major, delivered in blocks of frames: sink(t0, B, P) with P[b · K + k], K = 1 + n_fft/2.
// Windowing and FFT in double, rounding to complex64, then float32 magnitude and square (librosa's
// float32-input path). Blocks keep memory bounded for hour-long inputs.
void power_blocks(const float* x, int64_t n, int n_fft, int hop, PadMode pad,
                  const std::function<void(int64_t, int64_t, const float*)>& sink) {
  require(n_fft >= 2 && n_fft % 2 == 0 && n_fft <= (1 << 16), "stft", "n_fft must be even and in [2, 65536]");
  require(hop >= 1, "stft", "hop_length must be positive");
  const int64_t T = 1 + n / hop, K = n_fft / 2 + 1, half = n_fft / 2;
  const std::vector<double> w = hann_window_periodic(n_fft);
  const int64_t block = std::max<int64_t>(1, (int64_t(1) << 21) / n_fft);  // ~16 MB of frames at a time
  std::vector<float> out;
  for (int64_t t0 = 0; t0 < T; t0 += block) {
    const int64_t B = std::min(block, T - t0);
    torch::Tensor frames = torch::empty({B, n_fft}, torch::kFloat64);
    double* fp = frames.data_ptr<double>();
    out.resize(size_t(B * K));
    // Frames are independent (each row's FFT is the same at any batch size): split over the threads.
    at::parallel_for(0, B, 64, [&](int64_t b0, int64_t b1) {
      for (int64_t b = b0; b < b1; ++b) {
        const int64_t start = (t0 + b) * hop - half;
        double* row = fp + b * n_fft;
        for (int64_t j = 0; j < n_fft; ++j) {
          int64_t idx = padded_index(start + j, n, pad);
          row[j] = idx < 0 ? 0.0 : w[size_t(j)] * double(x[idx]);
        }
      }
      const torch::Tensor spec =
          torch::view_as_real(torch::fft::rfft(frames.narrow(0, b0, b1 - b0), n_fft, 1)).contiguous();
      const double* sp = spec.data_ptr<double>();
      for (int64_t i = 0; i < (b1 - b0) * K; ++i) {
        float m = abs_c64(float(sp[2 * i]), float(sp[2 * i + 1]));
        out[size_t(b0 * K + i)] = m * m;
      }
    });
    sink(t0, B, out.data());
  }
}

// S[i, t] = Σ_k B[i, k] · P[t, k] summed in float32 in k order (each product rounded first), as the
// reference BLAS did. Zero weights add exact zeros, so only each band's non-zero span is visited.
torch::Tensor mel_of_signal(const float* x, int64_t n, int n_fft, int hop, PadMode pad, const torch::Tensor& basis) {
  const int64_t M = basis.size(0), K = basis.size(1), T = 1 + n / hop;
  const float* bp = basis.data_ptr<float>();
  std::vector<int64_t> lo(size_t(M), 0), hi(size_t(M), -1);
  for (int64_t i = 0; i < M; ++i)
    for (int64_t k = 0; k < K; ++k)
      if (bp[i * K + k] != 0.0f) {
        if (hi[size_t(i)] < 0) lo[size_t(i)] = k;
        hi[size_t(i)] = k;
      }
  torch::Tensor S = torch::zeros({M, T}, torch::kFloat32);
  float* sp = S.data_ptr<float>();
  power_blocks(x, n, n_fft, hop, pad, [&](int64_t t0, int64_t B, const float* P) {
    at::parallel_for(0, B, 64, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      const float* pt = P + b * K;
      for (int64_t i = 0; i < M; ++i) {
        const float* bi = bp + i * K;
        float acc = 0.0f;
        for (int64_t k = lo[size_t(i)]; k <= hi[size_t(i)]; ++k) {
          float prod = bi[k] * pt[k];
          acc = acc + prod;
        }
        sp[i * T + t0 + b] = acc;
      }
    }
    });
  });
  return S;
}

double resolve_fmax(double fmax, int sr) { return fmax < 0 ? double(sr) / 2 : fmax; }

}  // namespace

float round_to_half(float v) { return float(c10::Half(v)); }

std::vector<double> hann_window_periodic(int n) {
  require(n >= 0, "window", "negative length");
  if (n <= 1) return std::vector<double>(size_t(n), 1.0);
  // scipy general_cosine on linspace(−π, π, n + 1), truncated to n points.
  std::vector<double> fac = linspace(-M_PI, M_PI, n + 1);
  std::vector<double> w(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) w[size_t(i)] = (0.0 + 0.5 * 1.0) + 0.5 * std::cos(fac[size_t(i)]);
  return w;
}

std::vector<double> fft_frequencies(int sample_rate, int n_fft) {
  return linspace(0.0, double(sample_rate) / 2, 1 + n_fft / 2);
}

double hz_to_mel(double hz) {
  double mel = (hz - 0.0) / kFSp;
  if (hz >= kMinLogHz) mel = kMinLogMel + std::log(hz / kMinLogHz) / kLogStep;
  return mel;
}

double mel_to_hz(double mel) {
  double hz = 0.0 + kFSp * mel;
  if (mel >= kMinLogMel) hz = kMinLogHz * std::exp(kLogStep * (mel - kMinLogMel));
  return hz;
}

std::vector<double> mel_frequencies(int n, double fmin, double fmax) {
  std::vector<double> m = linspace(hz_to_mel(fmin), hz_to_mel(fmax), n);
  for (double& v : m) v = mel_to_hz(v);
  return m;
}

torch::Tensor mel_basis(int sample_rate, int n_fft, int n_mels, double fmin, double fmax, bool float64) {
  require(sample_rate > 0 && n_fft >= 2 && n_mels >= 1 && n_mels <= 4096, "mel_basis", "invalid parameters");
  fmax = resolve_fmax(fmax, sample_rate);
  require(fmin >= 0 && fmax > fmin, "mel_basis", "need 0 <= fmin < fmax");
  const int K = 1 + n_fft / 2;
  const std::vector<double> fftfreqs = fft_frequencies(sample_rate, n_fft);
  const std::vector<double> mel_f = mel_frequencies(n_mels + 2, fmin, fmax);
  torch::Tensor out = torch::zeros({n_mels, K}, float64 ? torch::kFloat64 : torch::kFloat32);
  for (int i = 0; i < n_mels; ++i) {
    const double fd0 = mel_f[size_t(i + 1)] - mel_f[size_t(i)];
    const double fd1 = mel_f[size_t(i + 2)] - mel_f[size_t(i + 1)];
    const double enorm = 2.0 / (mel_f[size_t(i + 2)] - mel_f[size_t(i)]);
    for (int k = 0; k < K; ++k) {
      const double lower = -(mel_f[size_t(i)] - fftfreqs[size_t(k)]) / fd0;
      const double upper = (mel_f[size_t(i + 2)] - fftfreqs[size_t(k)]) / fd1;
      const double tri = std::max(0.0, std::min(lower, upper));
      if (float64)
        out.data_ptr<double>()[i * K + k] = tri * enorm;
      else  // weights are stored in float32, then scaled in double and stored again
        out.data_ptr<float>()[i * K + k] = float(double(float(tri)) * enorm);
    }
  }
  return out;
}

torch::Tensor stft_power(const float* x, int64_t n, int n_fft, int hop_length, PadMode pad) {
  check_signal(x, n, "stft");
  const int64_t K = n_fft / 2 + 1;
  torch::Tensor out = torch::empty({1 + n / std::max(hop_length, 1), K}, torch::kFloat32);
  power_blocks(x, n, n_fft, hop_length, pad, [&](int64_t t0, int64_t B, const float* P) {
    std::copy(P, P + B * K, out.data_ptr<float>() + t0 * K);
  });
  return out.t().contiguous();
}

torch::Tensor mel_power(const float* x, int64_t n, const MelOptions& o) {
  check_signal(x, n, "mel");
  std::vector<float> xh;
  if (o.float16_audio) {  // HA2G's dataset path: audio.astype('float16') before the mel
    xh.resize(size_t(n));
    for (int64_t i = 0; i < n; ++i) xh[size_t(i)] = round_to_half(x[i]);
    x = xh.data();
  }
  // The filter bank of these options, made once (a stream asks for it at every block).
  static std::mutex mu;
  static std::vector<std::pair<std::tuple<int, int, int, double, double>, torch::Tensor>> cache;
  const auto key = std::make_tuple(o.sample_rate, o.n_fft, o.n_mels, o.fmin, o.fmax);
  torch::Tensor basis;
  {
    const std::lock_guard<std::mutex> lock(mu);
    for (const auto& [k, b] : cache)
      if (k == key) basis = b;
    if (!basis.defined()) {
      basis = mel_basis(o.sample_rate, o.n_fft, o.n_mels, o.fmin, o.fmax);
      if (cache.size() < 16) cache.emplace_back(key, basis);
    }
  }
  return mel_of_signal(x, n, o.n_fft, o.hop_length, o.pad, basis);
}

namespace {
// power_to_db's float32 arithmetic, in the three steps LogMelSpool also takes apart: each element's log
// power, the reference's dB (from `ref`, or the input's maximum power), and the floor from the dB maximum.
inline float log_power_db(float s, float amin32) { return 10.0f * log10_f32(std::max(amin32, s)); }
inline float reference_db(double ref_value, double amin) { return float(10.0 * std::log10(std::max(amin, ref_value))); }
inline float db_floor(float db_max, double top_db) { return float(double(db_max) - top_db); }
}  // namespace

torch::Tensor power_to_db(const torch::Tensor& S0, double ref, double amin, double top_db) {
  require(amin > 0, "power_to_db", "amin must be positive");
  torch::Tensor out = S0.to(torch::kFloat32).contiguous().clone();
  require(out.numel() > 0, "power_to_db", "empty spectrogram");
  float* s = out.data_ptr<float>();
  const int64_t N = out.numel();
  const float amin32 = float(amin);
  float smax = -std::numeric_limits<float>::infinity();
  for (int64_t i = 0; i < N; ++i) smax = std::max(smax, s[i]);
  const float r32 = reference_db(ref < 0 ? double(smax) : ref, amin);
  float lmax = -std::numeric_limits<float>::infinity();
  for (int64_t i = 0; i < N; ++i) {
    s[i] = log_power_db(s[i], amin32) - r32;
    lmax = std::max(lmax, s[i]);
  }
  if (top_db >= 0) {
    const float floor = db_floor(lmax, top_db);
    for (int64_t i = 0; i < N; ++i) s[i] = std::max(s[i], floor);
  }
  return out;
}

torch::Tensor log_mel_db(const float* x, int64_t n, const MelOptions& o) {
  torch::Tensor db = power_to_db(mel_power(x, n, o), -1.0, o.amin, o.top_db);
  if (o.float16_output) db = db.to(torch::kHalf).to(torch::kFloat32);
  return db;
}

torch::Tensor onset_strength(const float* x, int64_t n, const OnsetOptions& o) {
  check_signal(x, n, "onset_strength");
  MelOptions mo;
  mo.sample_rate = o.sample_rate;
  mo.n_fft = o.n_fft;
  mo.hop_length = o.hop_length;
  mo.n_mels = o.n_mels;
  mo.fmax = o.fmax;
  mo.pad = o.pad;
  // Absolute dB (ref = 1), floored 80 dB below the clip maximum.
  torch::Tensor S = power_to_db(mel_power(x, n, mo), 1.0, 1e-10, 80.0);
  const int64_t B = S.size(0), T = S.size(1);
  const float* s = S.data_ptr<float>();
  const int lag = 1;
  const int64_t shift = lag + o.n_fft / (2 * o.hop_length);  // lag compensation + centring offset
  torch::Tensor env = torch::zeros({T}, torch::kFloat32);
  float* e = env.data_ptr<float>();
  std::vector<float> acc(size_t(std::max<int64_t>(T - lag, 0)), 0.0f);
  for (int64_t b = 0; b < B; ++b)  // numpy reduces over bands row by row
    for (int64_t j = 0; j + lag < T; ++j) acc[size_t(j)] += std::max(0.0f, s[b * T + j + lag] - s[b * T + j]);
  for (int64_t t = shift; t < T; ++t) e[t] = acc[size_t(t - shift)] / float(B);
  return env;
}

std::vector<int64_t> onset_frames_from_envelope(const torch::Tensor& env0, const OnsetOptions& o) {
  torch::Tensor env = env0.to(torch::kFloat32).contiguous().reshape({-1});
  const int64_t L = env.numel();
  std::vector<int64_t> peaks;
  if (L == 0) return peaks;
  std::vector<float> x(env.data_ptr<float>(), env.data_ptr<float>() + L);
  // Normalise to [0, 1] with librosa's safe division.
  float mn = *std::min_element(x.begin(), x.end());
  for (float& v : x) v = v - mn;
  float denom = *std::max_element(x.begin(), x.end()) + FLT_MIN;
  bool any = false;
  for (float& v : x) {
    v = v / denom;
    if (!std::isfinite(v)) return peaks;
    any = any || v != 0.0f;
  }
  if (!any) return peaks;
  // Peak-picking windows from librosa's defaults (30 ms / 0 ms / 100 ms / 100 ms / 30 ms).
  const double sr = o.sample_rate, hop = o.hop_length;
  auto frames_of = [&](double sec, double plus) { return int64_t(std::ceil(std::floor(sec * sr / hop) + plus)); };
  const int64_t pre_max = frames_of(0.03, 0), post_max = frames_of(0.0, 1), pre_avg = frames_of(0.10, 0),
                post_avg = frames_of(0.10, 1), wait = frames_of(0.03, 0);
  const float xmin = *std::min_element(x.begin(), x.end());
  // scipy maximum_filter1d(size, origin, mode='constant', cval=min): window [n − s1 − origin, n + s2 − origin].
  auto window = [](int64_t pre, int64_t post, int64_t* a, int64_t* b) {
    int64_t size = pre + post, s1 = size / 2, s2 = size - s1 - 1;
    int64_t origin = int64_t(std::ceil(0.5 * double(pre - post)));
    *a = -s1 - origin;
    *b = s2 - origin;
  };
  int64_t ma, mb, aa, ab;
  window(pre_max, post_max, &ma, &mb);
  window(pre_avg, post_avg, &aa, &ab);
  std::vector<float> mov_max(static_cast<size_t>(L)), mov_avg(static_cast<size_t>(L));
  for (int64_t i = 0; i < L; ++i) {
    float m = -std::numeric_limits<float>::infinity();
    for (int64_t j = i + ma; j <= i + mb; ++j) m = std::max(m, (j < 0 || j >= L) ? xmin : x[size_t(j)]);
    mov_max[size_t(i)] = m;
  }
  // scipy uniform_filter1d(mode='nearest'): running sum in double, divided at each output.
  const int64_t avg_len = ab - aa + 1;
  auto near = [&](int64_t j) { return double(x[size_t(std::clamp<int64_t>(j, 0, L - 1))]); };
  double tmp = 0.0;
  for (int64_t j = aa; j <= ab; ++j) tmp += near(j);
  mov_avg[0] = float(tmp / double(avg_len));
  for (int64_t i = 1; i < L; ++i) {
    tmp += near(i + ab) - near(i + aa - 1);
    mov_avg[size_t(i)] = float(tmp / double(avg_len));
  }
  // librosa overwrites the truncated edges with a float32 mean of x[max(0, n − pre) : n + post].
  auto trunc_mean = [&](int64_t i) {
    int64_t a = std::max<int64_t>(0, i - pre_avg), b = std::min<int64_t>(L, i + post_avg);
    float s = 0.0f;
    for (int64_t j = a; j < b; ++j) s += x[size_t(j)];
    return b > a ? s / float(b - a) : std::numeric_limits<float>::quiet_NaN();
  };
  for (int64_t i = 0; i - pre_avg < 0 && i < L; ++i) mov_avg[size_t(i)] = trunc_mean(i);
  for (int64_t i = std::max<int64_t>(0, L - post_avg); i < L; ++i) mov_avg[size_t(i)] = trunc_mean(i);
  const float delta = float(o.delta);
  double last = -std::numeric_limits<double>::infinity();
  for (int64_t i = 0; i < L; ++i) {
    float d = x[size_t(i)] == mov_max[size_t(i)] ? x[size_t(i)] : 0.0f;
    if (!(d >= mov_avg[size_t(i)] + delta)) continue;
    if (d == 0.0f) continue;
    if (double(i) > last + double(wait)) {
      peaks.push_back(i);
      last = double(i);
    }
  }
  return peaks;
}

std::vector<int64_t> onset_frames(const float* x, int64_t n, const OnsetOptions& o) {
  return onset_frames_from_envelope(onset_strength(x, n, o), o);
}

std::vector<double> frames_to_time(const std::vector<int64_t>& frames, int sample_rate, int hop_length) {
  std::vector<double> t;
  t.reserve(frames.size());
  for (int64_t f : frames) t.push_back(double(f * hop_length) / double(sample_rate));
  return t;
}

std::vector<double> onset_times(const float* x, int64_t n, const OnsetOptions& o) {
  return frames_to_time(onset_frames(x, n, o), o.sample_rate, o.hop_length);
}

SampleSource samples_from_memory(const float* x, int64_t n) {
  auto pos = std::make_shared<int64_t>(0);
  return [x, n, pos](float* dst, int64_t max) -> int64_t {
    const int64_t k = std::max<int64_t>(0, std::min(max, n - *pos));
    std::copy(x + *pos, x + *pos + k, dst);
    *pos += k;
    return k;
  };
}

torch::Tensor log_mel_db_blockwise(const float* x, int64_t n, const MelOptions& o, int64_t block_frames) {
  require(x != nullptr && n > 0, "audio", "no samples");
  return log_mel_db_stream(samples_from_memory(x, n), o, nullptr, block_frames).to(torch::kFloat32);
}

namespace {
// A float32 tensor in its own anonymous mapping, apart from malloc's heap: the frames kept across the blocks
// of log_mel_db_stream would otherwise sit between each block's (much larger) freed temporaries, and the
// heap would grow by those at every block (measured: 16 MB per 2048 frames, 630 MB for an hour).
torch::Tensor mapped_empty(std::vector<int64_t> shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  const size_t bytes = size_t(std::max<int64_t>(n, 1)) * sizeof(float);
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  return torch::from_blob(p, shape, [bytes](void* q) { ::munmap(q, bytes); }, torch::kFloat32);
}
}  // namespace

// The spool's log power, frame-major: (F, n_mels) float32 blocks in memory, or one scratch file.
struct LogMelSpool::Store {
  std::unique_ptr<ScratchFile> file;
  std::vector<torch::Tensor> parts;  // memory: (F, n_mels) each
  std::vector<int64_t> part_start;   // first frame of each part
  int64_t n_mels = 0;
  void append(const float* p, int64_t frames, int64_t at) {
    if (file) {
      file->append(p, size_t(frames * n_mels) * sizeof(float));
      return;
    }
    parts.push_back(mapped_empty({frames, n_mels}));
    std::copy(p, p + frames * n_mels, parts.back().data_ptr<float>());
    part_start.push_back(at);
  }
};

LogMelSpool::LogMelSpool(const SampleSource& read, const MelOptions& o, int64_t block_frames, Storage where)
    : store_(std::make_unique<Store>()) {
  require(bool(read), "audio", "no sample source");
  require(block_frames >= 1, "log_mel_db_stream", "block_frames must be ≥ 1");
  require(o.amin > 0, "power_to_db", "amin must be positive");
  n_mels_ = o.n_mels;
  half_ = o.float16_output;
  store_->n_mels = n_mels_;
  if (where == Storage::kScratchFile) {
    try {
      store_->file = std::make_unique<ScratchFile>();
    } catch (const Error&) {
      store_->file.reset();  // no usable temp folder: keep it in memory
    }
  }
  const float amin32 = float(o.amin);
  float smax = -std::numeric_limits<float>::infinity();
  float l1max = -std::numeric_limits<float>::infinity(), l1min = std::numeric_limits<float>::infinity();
  std::vector<float> fm;  // one block, frame-major
  // power_to_db's per-element first step (the log power); the input-wide reference comes at read time.
  auto add_block = [&](const torch::Tensor& power, int64_t col0, int64_t frames) {
    const torch::Tensor p = power.narrow(1, col0, frames).contiguous();  // (n_mels, frames)
    const float* src = p.data_ptr<float>();
    fm.resize(size_t(frames * n_mels_));
    // Over the threads by bands; maxima and minima do not depend on the order they are taken in.
    std::mutex mu;
    at::parallel_for(0, n_mels_, 16, [&](int64_t m0, int64_t m1) {
      float smax_p = -std::numeric_limits<float>::infinity();
      float l1max_p = -std::numeric_limits<float>::infinity(), l1min_p = std::numeric_limits<float>::infinity();
      for (int64_t m = m0; m < m1; ++m)
        for (int64_t t = 0; t < frames; ++t) {
          const float s = src[m * frames + t];
          smax_p = std::max(smax_p, s);
          const float l1 = log_power_db(s, amin32);
          l1max_p = std::max(l1max_p, l1);
          l1min_p = std::min(l1min_p, l1);
          fm[size_t(t * n_mels_ + m)] = l1;
        }
      const std::lock_guard<std::mutex> lock(mu);
      smax = std::max(smax, smax_p);
      l1max = std::max(l1max, l1max_p);
      l1min = std::min(l1min, l1min_p);
    });
    store_->append(fm.data(), frames, n_frames_);
    n_frames_ += frames;
  };

  const int64_t hop = o.hop_length;
  // The samples not yet consumed: buf[i] is sample buf0 + i. `total` counts everything read so far.
  std::vector<float> buf;
  int64_t buf0 = 0, total = 0;
  bool eof = false;
  const int64_t kRead = 1 << 16;
  auto fill = [&](int64_t upto) {  // until `upto` samples have been read or the source ends
    while (!eof && total < upto) {
      const size_t at = buf.size();
      buf.resize(at + size_t(kRead));
      const int64_t got = read(buf.data() + at, kRead);
      require(got >= 0 && got <= kRead, "audio", "the sample source returned " + std::to_string(got));
      buf.resize(at + size_t(got));
      total += got;
      if (got == 0) eof = true;
    }
  };
  if (o.n_fft != 2 * hop) {
    // Other geometries do not split into blocks this way: the whole signal in one call.
    fill(std::numeric_limits<int64_t>::max());
    require(total > 0, "audio", "no samples");
    const torch::Tensor power = mel_power(buf.data(), total, o);
    add_block(power, 0, power.size(1));
  } else {
    // Frame f is centred at f·hop with a window of n_fft = 2·hop samples, so frames [f0, f1) need samples
    // [(f0 − 1)·hop, f1·hop): a segment with that extent, centred with padding as usual, reproduces them as
    // its local frames 1..(f1 − f0). At the ends of the input the segment's own padding IS the global
    // padding, so the first block starts at sample 0 (local frame k = global k) and the last one ends at n;
    // a tiny last block (< 4 frames) would be too short for reflect padding and is folded into the one
    // before. So block [f0, f0 + block_frames) is not the last exactly when the input has at least
    // (f0 + block_frames + 3)·hop samples (T = 1 + n/hop ≥ f0 + block_frames + 4): reading that far ahead
    // decides it without knowing the length.
    for (int64_t f0 = 0;;) {
      fill((f0 + block_frames + 3) * hop);
      const bool last = total < (f0 + block_frames + 3) * hop;
      if (last) require(total > 0, "audio", "no samples");
      const int64_t T = 1 + total / hop;  // final when `last`
      const int64_t f1 = last ? T : f0 + block_frames;
      const int64_t s0 = f0 == 0 ? 0 : (f0 - 1) * hop;
      const int64_t s1 = last ? total : f1 * hop;
      add_block(mel_power(buf.data() + (s0 - buf0), s1 - s0, o), f0 == 0 ? 0 : 1, f1 - f0);
      if (last) break;
      // The next block starts at sample f1·hop − hop: drop what comes before it.
      const int64_t keep_from = (f1 - 1) * hop;
      buf.erase(buf.begin(), buf.begin() + (keep_from - buf0));
      buf0 = keep_from;
      f0 = f1;
    }
  }
  n_samples_ = total;
  // power_to_db(ref = max): the reference from the maximum power, then dB = l1 − ref; the dB maximum is
  // (l1max − ref) (float subtraction is monotone), so the floor is known before any frame is converted.
  ref_db_ = reference_db(double(smax), o.amin);
  has_floor_ = o.top_db >= 0;
  if (has_floor_) floor_ = db_floor(l1max - ref_db_, o.top_db);
  min_l1_ = l1min;
}

LogMelSpool::~LogMelSpool() = default;

bool LogMelSpool::on_disk() const { return bool(store_->file); }

float LogMelSpool::finish_value(float l1) const {
  float v = l1 - ref_db_;
  if (has_floor_) v = std::max(v, floor_);
  return half_ ? round_to_half(v) : v;
}

float LogMelSpool::min_value() const { return finish_value(min_l1_); }

void LogMelSpool::read_log_power(int64_t f0, int64_t n, float* dst) const {
  require(f0 >= 0 && n >= 0 && f0 + n <= n_frames_, "spectrogram",
          "frames [" + std::to_string(f0) + ", " + std::to_string(f0 + n) + ") out of range (" +
              std::to_string(n_frames_) + " frames)");
  if (store_->file) {
    store_->file->read_at(uint64_t(f0 * n_mels_) * sizeof(float), dst, size_t(n * n_mels_) * sizeof(float));
    return;
  }
  const auto& starts = store_->part_start;
  size_t k = size_t(std::upper_bound(starts.begin(), starts.end(), f0) - starts.begin()) - 1;
  for (int64_t f = f0; f < f0 + n; ++k) {
    const torch::Tensor& part = store_->parts[k];
    const int64_t off = f - starts[k], take = std::min(part.size(0) - off, f0 + n - f);
    const float* src = part.data_ptr<float>() + off * n_mels_;
    std::copy(src, src + take * n_mels_, dst + (f - f0) * n_mels_);
    f += take;
  }
}

torch::Tensor LogMelSpool::frames(int64_t f0, int64_t n) const {
  std::vector<float> fm(size_t(n * n_mels_));
  read_log_power(f0, n, fm.data());
  torch::Tensor out = torch::empty({n_mels_, n}, torch::kFloat32);
  float* d = out.data_ptr<float>();
  for (int64_t t = 0; t < n; ++t)
    for (int64_t m = 0; m < n_mels_; ++m) d[m * n + t] = finish_value(fm[size_t(t * n_mels_ + m)]);
  return out;
}

torch::Tensor LogMelSpool::all() const {
  torch::Tensor out = torch::empty({n_mels_, n_frames_}, half_ ? torch::kHalf : torch::kFloat32);
  const int64_t kBlock = 2048;
  for (int64_t f0 = 0; f0 < n_frames_; f0 += kBlock) {
    const int64_t n = std::min(kBlock, n_frames_ - f0);
    out.narrow(1, f0, n).copy_(frames(f0, n));  // values already rounded: the half copy is exact
  }
  return out;
}

torch::Tensor log_mel_db_stream(const SampleSource& read, const MelOptions& o, int64_t* n_samples,
                                int64_t block_frames) {
  const LogMelSpool spool(read, o, block_frames, LogMelSpool::Storage::kMemory);
  if (n_samples) *n_samples = spool.n_samples();
  return spool.all();
}

int64_t spectrogram_length_from_motion_length(int64_t n_frames, double fps, const MelOptions& o) {
  const double t = double(n_frames) / fps;
  // Python's round (half to even), as the published dataset code calls it.
  return int64_t(std::nearbyint((t * o.sample_rate - o.n_fft) / o.hop_length + 1.0));
}

}  // namespace ha2g
