// Parity checkers for the audio front-end: librosa_audio (resampling, mel power, dB, float16 dB, the
// float16-audio dataset path, onsets; 0.8.1 and 0.9.2) and librosa_filters (bases, windows, tables).
#include <c10/util/Half.h>

#include <cmath>
#include <cstdio>

#include "audio/audio.h"
#include "parity/checks.h"

namespace ha2g::parity {
namespace {

std::vector<float> as_vector(const torch::Tensor& t) {
  torch::Tensor c = t.to(torch::kFloat32).contiguous().reshape({-1});
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

torch::Tensor i64_tensor(const std::vector<int64_t>& v) {
  return torch::tensor(std::vector<int64_t>(v.begin(), v.end()), torch::kInt64).reshape({int64_t(v.size())});
}

torch::Tensor f64_tensor(const std::vector<double>& v) {
  return torch::tensor(std::vector<double>(v.begin(), v.end()), torch::kFloat64).reshape({int64_t(v.size())});
}

// Ordered integer of a float16 bit pattern, so that adjacent representable values differ by 1.
int ordered_half(c10::Half h) {
  int bits = h.x;
  return (bits & 0x8000) ? -(bits & 0x7FFF) : (bits & 0x7FFF);
}

// float16 dB: within 1e-4 dB everywhere except at most 0.1 % of the entries (at least one) that may be
// exactly one float16 ulp apart — the CPU-dependence margin documented with the fixtures.
void check_f16(Report& r, const std::string& name, const torch::Tensor& db32, const torch::Tensor& expected) {
  if (db32.sizes() != expected.sizes()) {
    r.check(name, db32, expected, 1e-4);  // reports the shape mismatch
    return;
  }
  torch::Tensor got = db32.to(torch::kHalf).contiguous(), exp = expected.to(torch::kHalf).contiguous();
  const c10::Half* g = got.data_ptr<c10::Half>();
  const c10::Half* e = exp.data_ptr<c10::Half>();
  const int64_t n = got.numel();
  int64_t off = 0, bad = 0;
  double max_abs = 0;
  for (int64_t i = 0; i < n; ++i) {
    double d = std::fabs(double(float(g[i])) - double(float(e[i])));
    max_abs = std::max(max_abs, d);
    if (d <= 1e-4) continue;
    if (std::abs(ordered_half(g[i]) - ordered_half(e[i])) == 1)
      ++off;
    else
      ++bad;
  }
  const int64_t allowed = std::max<int64_t>(1, n / 1000);
  char note[160];
  std::snprintf(note, sizeof note, "%lld of %lld one f16 ulp apart (allowed %lld), %lld further off, max %.3g dB",
                (long long)off, (long long)n, (long long)allowed, (long long)bad, max_abs);
  r.check_true(name, bad == 0 && off <= allowed, note);
}

void check_mel_path(const Fixture& f, Report& r, const std::vector<float>& x, const std::string& prefix) {
  if (!f.has(prefix + ".mel_power")) return;
  MelOptions o;
  o.pad = prefix == "alt_v092" ? PadMode::kZeros : PadMode::kReflect;
  o.float16_audio = prefix == "f16in";
  torch::Tensor P = mel_power(x.data(), int64_t(x.size()), o);
  const torch::Tensor& expP = f.expected(prefix + ".mel_power");
  r.check_rel(prefix + ".mel_power", P, expP, 1e-5, 1e-6 * expP.max().item<double>());
  torch::Tensor db = power_to_db(P);
  if (f.has(prefix + ".mel_db")) r.check(prefix + ".mel_db", db, f.expected(prefix + ".mel_db"), 1e-4);
  if (f.has(prefix + ".mel_db_f16")) check_f16(r, prefix + ".mel_db_f16", db, f.expected(prefix + ".mel_db_f16"));
}

void check_onset_path(const Fixture& f, Report& r, const std::vector<float>& x, const std::string& prefix) {
  if (!f.has(prefix + ".onset_env")) return;
  OnsetOptions o = prefix == "alt_v092" ? OnsetOptions::librosa_0_9_2() : OnsetOptions();
  torch::Tensor env = onset_strength(x.data(), int64_t(x.size()), o);
  r.check(prefix + ".onset_env", env, f.expected(prefix + ".onset_env"), 1e-5);
  std::vector<int64_t> frames = onset_frames_from_envelope(env, o);
  if (f.has(prefix + ".onset_frames")) r.check(prefix + ".onset_frames", i64_tensor(frames), f.expected(prefix + ".onset_frames"), 0);
  if (f.has(prefix + ".onset_times"))
    r.check(prefix + ".onset_times", f64_tensor(frames_to_time(frames, o.sample_rate, o.hop_length)),
            f.expected(prefix + ".onset_times"), 1e-12);
}

}  // namespace

void check_librosa_audio(const Fixture& f, Report& r) {
  const std::vector<float> x = as_vector(f.in("audio"));

  if (f.has("out.resampled_16k")) {
    const int sr_native = std::stoi(f.file.meta("sr_native", "0"));
    torch::Tensor native = f.in("audio_native").to(torch::kFloat32).contiguous();
    Audio a;
    a.sample_rate = sr_native;
    if (native.dim() == 2) {  // (channels, N) → interleaved
      a.channels = int(native.size(0));
      a.samples = as_vector(native.t().contiguous());
    } else {
      a.channels = 1;
      a.samples = as_vector(native);
    }
    std::vector<float> mono = downmix_mean(a);
    if (f.has("in.audio_native_mono"))
      r.check("in.audio_native_mono (downmix)", torch::from_blob(mono.data(), {int64_t(mono.size())}, torch::kFloat32),
              f.in("audio_native_mono"), 0);
    std::vector<float> y = resample(mono, sr_native, 16000, Resampler::kResampy022);
    r.check("out.resampled_16k", torch::from_blob(y.data(), {int64_t(y.size())}, torch::kFloat32),
            f.out("resampled_16k"), 1e-6);
    if (f.has("alt_v092.resampled_16k")) {
      std::vector<float> y2 = resample(mono, sr_native, 16000, Resampler::kResampy042);
      r.check("alt_v092.resampled_16k", torch::from_blob(y2.data(), {int64_t(y2.size())}, torch::kFloat32),
              f.file.at("alt_v092.resampled_16k"), 1e-6);
    }
  }

  for (const char* p : {"out", "f16in", "alt_v092"}) check_mel_path(f, r, x, p);
  for (const char* p : {"out", "alt_v092"}) check_onset_path(f, r, x, p);

  // Intermediates, where stored: |STFT|² and the onset envelope's internal dB spectrogram.
  if (f.has("dbg.stft_power")) {
    const torch::Tensor& e = f.file.at("dbg.stft_power");
    r.check_rel("dbg.stft_power", stft_power(x.data(), int64_t(x.size()), 1024, 512, PadMode::kReflect), e, 1e-5,
                1e-6 * e.max().item<double>());
  }
  if (f.has("dbg.onset_mel_db")) {
    MelOptions o;
    o.n_fft = 2048;
    o.fmax = 11025;
    r.check("dbg.onset_mel_db", power_to_db(mel_power(x.data(), int64_t(x.size()), o), 1.0),
            f.file.at("dbg.onset_mel_db"), 1e-4);
  }
}

void check_librosa_filters(const Fixture& f, Report& r) {
  auto chk = [&](const std::string& key, const torch::Tensor& got, double tol) {
    if (f.has(key)) r.check(key, got, f.expected(key), tol);
  };
  chk("out.mel_basis", mel_basis(16000, 1024, 128), 1e-7);
  chk("ref64.mel_basis", mel_basis(16000, 1024, 128, 0.0, -1.0, true), 1e-12);
  chk("out.onset_mel_basis", mel_basis(16000, 2048, 128, 0.0, 11025.0), 1e-7);
  chk("alt_v092.mel_basis", mel_basis(16000, 1024, 128), 1e-7);
  chk("alt_v092.onset_mel_basis", mel_basis(16000, 2048, 128, 0.0, 8000.0), 1e-7);
  chk("out.mel_band_edges_hz", f64_tensor(mel_frequencies(130, 0.0, 8000.0)), 1e-9);
  chk("out.onset_mel_band_edges_hz", f64_tensor(mel_frequencies(130, 0.0, 11025.0)), 1e-9);
  chk("out.fft_freqs_1024", f64_tensor(fft_frequencies(16000, 1024)), 0);
  chk("out.window_hann_1024", f64_tensor(hann_window_periodic(1024)), 1e-15);
  chk("out.window_hann_2048", f64_tensor(hann_window_periodic(2048)), 1e-15);
  chk("out.resampy_kaiser_best_half_window", f64_tensor(resampy_filter(Resampler::kResampy022).half_window), 1e-15);
}

}  // namespace ha2g::parity
