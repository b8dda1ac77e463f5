// resampy kaiser_best ports (0.2.2 and 0.4.2, bit-faithful accumulation order) and the soxr HQ option.
#include "audio/resample.h"

#include <soxr.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <thread>

#include "common/error.h"

namespace ha2g {
namespace {

struct FilterParams {
  int num_zeros, precision;
  double rolloff, beta;
};
// resampy 0.2.2 ships kaiser_best as a table; these are the parameters it was made from. resampy 0.3+
// regenerated it with other parameters (Debian's 0.4.2 table matches this formula).
constexpr FilterParams kResampy022Params{64, 512, 0.9475937167399596, 14.769656459379492};
constexpr FilterParams kResampy042Params{50, 8192, 0.917347, 12.9846};

// Modified Bessel function I0 by its power series Σ ((x/2)^2)^k / (k!)^2, summed in long double so that
// the result rounded to double is as good as scipy's Chebyshev form (all terms are positive).
double bessel_i0(double x) {
  long double q = (long double)x * x / 4.0L, term = 1.0L, sum = 1.0L;
  for (int k = 1; k < 500; ++k) {
    term *= q / ((long double)k * k);
    sum += term;
    if (term < sum * 1e-21L) break;
  }
  return double(sum);
}

SincFilter make_filter(const FilterParams& p) {
  const int64_t n = int64_t(p.precision) * p.num_zeros;
  SincFilter f;
  f.precision = p.precision;
  f.half_window.resize(size_t(n + 1));
  const double step = double(p.num_zeros) / double(n);  // numpy linspace(0, num_zeros, n + 1)
  const double i0_beta = bessel_i0(p.beta);
  const double alpha = double(n);  // scipy kaiser(2n + 1): alpha = (M − 1) / 2
  for (int64_t j = 0; j <= n; ++j) {
    double u = j == n ? double(p.num_zeros) : double(j) * step;
    double xs = p.rolloff * u;
    double y = M_PI * (xs == 0.0 ? 1.0e-20 : xs);  // numpy sinc
    double sinc_win = p.rolloff * (std::sin(y) / y);
    double r = double(j) / alpha;
    double taper = bessel_i0(p.beta * std::sqrt(1.0 - r * r)) / i0_beta;
    f.half_window[size_t(j)] = taper * sinc_win;
  }
  return f;
}

// The resampy inner loop for one output range [t0, t1). y is float32 and every tap is accumulated as
// fl32(y + w·x) in double, left wing (i increasing) then right wing (k increasing), as numba runs it.
void resampy_range(const float* x, int64_t n_orig, float* y, const double* tau, int64_t t0, int64_t t1,
                   const std::vector<double>& win, const std::vector<double>& delta, int precision, double scale) {
  const int64_t nwin = int64_t(win.size());
  const int64_t index_step = int64_t(scale * precision);
  for (int64_t t = t0; t < t1; ++t) {
    const double time_register = tau[t];
    const int64_t n = int64_t(time_register);
    double frac = scale * (time_register - double(n));
    double index_frac = frac * precision;
    int64_t offset = int64_t(index_frac);
    double eta = index_frac - double(offset);
    float acc = 0.0f;
    const int64_t i_max = std::min(n + 1, (nwin - offset) / index_step);
    for (int64_t i = 0; i < i_max; ++i) {
      const int64_t k = offset + i * index_step;
      const double weight = win[size_t(k)] + eta * delta[size_t(k)];
      acc = float(double(acc) + weight * double(x[n - i]));
    }
    frac = scale - frac;
    index_frac = frac * precision;
    offset = int64_t(index_frac);
    eta = index_frac - double(offset);
    const int64_t k_max = std::min(n_orig - n - 1, (nwin - offset) / index_step);
    for (int64_t i = 0; i < k_max; ++i) {
      const int64_t k = offset + i * index_step;
      const double weight = win[size_t(k)] + eta * delta[size_t(k)];
      acc = float(double(acc) + weight * double(x[n + i + 1]));
    }
    y[t] = acc;
  }
}

std::vector<float> resampy(const float* x, int64_t n, int sr_in, int sr_out, Resampler which) {
  const double ratio = double(sr_out) / double(sr_in);
  int64_t n_out;
  if (which == Resampler::kResampy042)
    n_out = int64_t(double(n * int64_t(sr_out)) / double(sr_in));  // resampy #111: n·sr_new/sr_orig
  else
    n_out = int64_t(double(n) * ratio);
  const SincFilter& f = resampy_filter(which);
  std::vector<double> win = f.half_window;
  if (ratio < 1.0)
    for (double& w : win) w *= ratio;
  std::vector<double> delta(win.size(), 0.0);
  for (size_t j = 0; j + 1 < win.size(); ++j) delta[j] = win[j + 1] - win[j];
  const double scale = std::min(1.0, ratio);
  const double time_increment = 1.0 / ratio;
  // 0.2.2 advances its time register by repeated addition; 0.4.2 computes t · increment.
  std::vector<double> tau(size_t(std::max<int64_t>(n_out, 0)));
  double reg = 0.0;
  for (int64_t t = 0; t < n_out; ++t) {
    if (which == Resampler::kResampy042) {
      tau[size_t(t)] = double(t) * time_increment;
    } else {
      tau[size_t(t)] = reg;
      reg += time_increment;
    }
  }
  std::vector<float> y(size_t(std::max<int64_t>(n_out, 0)), 0.0f);
  // Output samples are independent: split them over threads.
  const int64_t per = 8192;
  int nthreads = int(std::min<int64_t>(std::max(1u, std::thread::hardware_concurrency()), (n_out + per - 1) / per));
  if (nthreads <= 1) {
    resampy_range(x, n, y.data(), tau.data(), 0, n_out, win, delta, f.precision, scale);
  } else {
    std::vector<std::thread> pool;
    const int64_t chunk = (n_out + nthreads - 1) / nthreads;
    for (int i = 0; i < nthreads; ++i) {
      int64_t a = i * chunk, b = std::min(n_out, a + chunk);
      if (a >= b) break;
      pool.emplace_back([&, a, b] { resampy_range(x, n, y.data(), tau.data(), a, b, win, delta, f.precision, scale); });
    }
    for (auto& th : pool) th.join();
  }
  return y;
}

std::vector<float> soxr_hq(const float* x, int64_t n, int sr_in, int sr_out, int64_t n_target) {
  std::vector<float> y(size_t(n_target), 0.0f);
  size_t idone = 0, odone = 0;
  soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  soxr_quality_spec_t q = soxr_quality_spec(SOXR_HQ, 0);
  soxr_error_t err = soxr_oneshot(double(sr_in), double(sr_out), 1, x, size_t(n), &idone, y.data(), y.size(), &odone,
                                  &io, &q, nullptr);
  if (err) fail("soxr", std::string("resampling failed: ") + soxr_strerror(err));
  return y;
}

}  // namespace

Resampler parse_resampler(const std::string& name, const std::string& where) {
  if (name == "resampy" || name == "resampy-0.2.2" || name == "kaiser_best") return Resampler::kResampy022;
  if (name == "resampy-0.4.2") return Resampler::kResampy042;
  if (name == "soxr_hq" || name == "soxr") return Resampler::kSoxrHQ;
  fail(where, "unknown resampler '" + name + "' (resampy, resampy-0.4.2, soxr_hq)");
}

std::string resampler_name(Resampler r) {
  switch (r) {
    case Resampler::kResampy022: return "resampy-0.2.2";
    case Resampler::kResampy042: return "resampy-0.4.2";
    case Resampler::kSoxrHQ: return "soxr_hq";
  }
  return "?";
}

const SincFilter& resampy_filter(Resampler r) {
  static std::once_flag once022, once042;
  static SincFilter f022, f042;
  if (r == Resampler::kResampy042) {
    std::call_once(once042, [] { f042 = make_filter(kResampy042Params); });
    return f042;
  }
  std::call_once(once022, [] { f022 = make_filter(kResampy022Params); });
  return f022;
}

std::vector<float> resample(const float* x, int64_t n, int sr_in, int sr_out, Resampler r) {
  require(sr_in > 0 && sr_out > 0, "resample",
          "invalid sample rates " + std::to_string(sr_in) + " -> " + std::to_string(sr_out));
  require(n > 0, "resample", "no samples to resample");
  for (int64_t i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) fail("resample", "input contains NaN or infinite samples");
  if (sr_in == sr_out) return std::vector<float>(x, x + n);
  // librosa: n_samples = ceil(n · ratio) in double, then fix_length (pad with zeros / truncate).
  const double ratio = double(sr_out) / double(sr_in);
  const int64_t n_target = int64_t(std::ceil(double(n) * ratio));
  std::vector<float> y;
  if (r == Resampler::kSoxrHQ) {
    y = soxr_hq(x, n, sr_in, sr_out, n_target);
  } else {
    y = resampy(x, n, sr_in, sr_out, r);
  }
  y.resize(size_t(n_target), 0.0f);
  return y;
}

}  // namespace ha2g

#include "audio/wav.h"

namespace ha2g {
std::vector<float> load_audio_16k(const std::string& path, Resampler r, int target_rate, int64_t max_frames) {
  Audio a = load_audio(path, max_frames);
  std::vector<float> mono = downmix_mean(a);
  if (a.sample_rate == target_rate) return mono;
  try {
    return resample(mono, a.sample_rate, target_rate, r);
  } catch (const Error& e) {
    fail(path, e.detail());
  }
}
}  // namespace ha2g
