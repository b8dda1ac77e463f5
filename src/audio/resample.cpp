// resampy kaiser_best ports (0.2.2 and 0.4.2, bit-faithful accumulation order) and the soxr HQ option,
// one-shot and streamed (the one-shot form is the stream fed once).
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

// The resampy inner loop for `count` output samples at time registers tau[0..count). x holds the input
// from absolute index x0 on (the streaming buffer); n_orig is the input length as far as the right wing
// may reach. y is float32 and every tap is accumulated as fl32(y + w·x) in double, left wing (i
// increasing) then right wing (k increasing), as numba runs it. That sum is one long dependent chain per
// output (~13 cycles a tap: convert, add, convert), so kLanes outputs are accumulated side by side, each
// in its own order: the same operations on the same values, bit for bit, several times the throughput.
constexpr int kLanes = 8;

struct Wing {
  int64_t offset = 0, taps = 0;
  double eta = 0;
};

void resampy_range(const float* x, int64_t x0, int64_t n_orig, float* y, const double* tau, int64_t count,
                   const std::vector<double>& win, const std::vector<double>& delta, int precision, double scale) {
  const int64_t nwin = int64_t(win.size());
  const int64_t index_step = int64_t(scale * precision);
  const double* W = win.data();
  const double* D = delta.data();
  for (int64_t j0 = 0; j0 < count; j0 += kLanes) {
    const int L = int(std::min<int64_t>(kLanes, count - j0));
    int64_t n[kLanes];
    Wing left[kLanes], right[kLanes];
    float acc[kLanes];
    for (int l = 0; l < L; ++l) {
      const double time_register = tau[j0 + l];
      n[l] = int64_t(time_register);
      double frac = scale * (time_register - double(n[l]));
      double index_frac = frac * precision;
      left[l].offset = int64_t(index_frac);
      left[l].eta = index_frac - double(left[l].offset);
      left[l].taps = std::min(n[l] + 1, (nwin - left[l].offset) / index_step);
      frac = scale - frac;
      index_frac = frac * precision;
      right[l].offset = int64_t(index_frac);
      right[l].eta = index_frac - double(right[l].offset);
      right[l].taps = std::min(n_orig - n[l] - 1, (nwin - right[l].offset) / index_step);
      acc[l] = 0.0f;
    }
    // A wing for all lanes: the taps they all have side by side, then each lane's remaining ones. `sign`
    // −1 walks the input left of n (x[n − i]), +1 right of it (x[n + 1 + i]).
    auto wing = [&](const Wing* wg, int sign) {
      int64_t common = INT64_MAX;
      for (int l = 0; l < L; ++l) common = std::min(common, std::max<int64_t>(wg[l].taps, 0));
      const float* xs[kLanes];
      for (int l = 0; l < L; ++l) xs[l] = x + (sign < 0 ? n[l] : n[l] + 1) - x0;
      if (L == kLanes) {
        for (int64_t i = 0; i < common; ++i) {
          const int64_t step = i * index_step, xi = sign < 0 ? -i : i;
          for (int l = 0; l < kLanes; ++l) {
            const int64_t k = wg[l].offset + step;
            const double weight = W[k] + wg[l].eta * D[k];
            acc[l] = float(double(acc[l]) + weight * double(xs[l][xi]));
          }
        }
      } else {
        common = 0;
      }
      for (int l = 0; l < L; ++l)
        for (int64_t i = common; i < wg[l].taps; ++i) {
          const int64_t k = wg[l].offset + i * index_step;
          const double weight = W[k] + wg[l].eta * D[k];
          acc[l] = float(double(acc[l]) + weight * double(xs[l][sign < 0 ? -i : i]));
        }
    };
    wing(left, -1);
    wing(right, +1);
    for (int l = 0; l < L; ++l) y[j0 + l] = acc[l];
  }
}

// librosa's output length: ceil(n · sr_out / sr_in) in double.
int64_t librosa_length(int64_t n, int sr_in, int sr_out) {
  return int64_t(std::ceil(double(n) * (double(sr_out) / double(sr_in))));
}

}  // namespace

struct StreamResampler::Impl {
  int sr_in = 0, sr_out = 0;
  Resampler which = Resampler::kResampy022;
  double ratio = 1;
  int64_t n_in = 0, n_out = 0;
  bool finished = false;

  // resampy: the filter (scaled for downsampling), the input from absolute index buf0 on, and the
  // time register of the next output sample (0.2.2 advances it by repeated addition, as resampy does).
  std::vector<double> win, delta;
  int precision = 0;
  double scale = 1, time_increment = 1;
  int64_t reach = 0;  // the most input samples one wing of the filter touches
  std::vector<float> buf;
  int64_t buf0 = 0, t_next = 0;
  double reg = 0;
  std::vector<double> tau;

  // soxr: its output past librosa's length for the input so far is held back (it may be cut at the end).
  soxr_t soxr = nullptr;
  std::vector<float> held, scratch;

  ~Impl() {
    if (soxr) soxr_delete(soxr);
  }

  double register_of(int64_t t) const { return which == Resampler::kResampy042 ? double(t) * time_increment : reg; }

  // Computes resampy outputs from t_next on: those whose right wing lies inside the input so far, or with
  // `final`, all up to resampy's own length.
  void resampy_emit(bool final, std::vector<float>& out) {
    int64_t stop = INT64_MAX;
    if (final) {
      stop = which == Resampler::kResampy042 ? int64_t(double(n_in * int64_t(sr_out)) / double(sr_in))  // resampy #111
                                             : int64_t(double(n_in) * ratio);
      require(t_next <= stop, "resample", "internal error: streamed past the end of the output");
    }
    tau.clear();
    for (int64_t t = t_next; t < stop; ++t) {
      const double r = register_of(t);
      if (!final && int64_t(r) + 1 + reach > n_in) break;
      tau.push_back(r);
      if (which != Resampler::kResampy042) reg += time_increment;
    }
    const int64_t count = int64_t(tau.size());
    if (count > 0) {
      const size_t base = out.size();
      out.resize(base + size_t(count));
      float* y = out.data() + base;
      // Output samples are independent: split them over threads.
      const int64_t per = 8192;
      const int nthreads =
          int(std::min<int64_t>(std::max(1u, std::thread::hardware_concurrency()), (count + per - 1) / per));
      if (nthreads <= 1) {
        resampy_range(buf.data(), buf0, n_in, y, tau.data(), count, win, delta, precision, scale);
      } else {
        std::vector<std::thread> pool;
        const int64_t chunk = (count + nthreads - 1) / nthreads;
        for (int i = 0; i < nthreads; ++i) {
          const int64_t a = i * chunk, b = std::min(count, a + chunk);
          if (a >= b) break;
          pool.emplace_back([&, a, b] {
            resampy_range(buf.data(), buf0, n_in, y + a, tau.data() + a, b - a, win, delta, precision, scale);
          });
        }
        for (auto& th : pool) th.join();
      }
      t_next += count;
      n_out += count;
    }
    // Drop the input no later output can reach (amortised: only when a large part is dead).
    const int64_t keep_from = std::max<int64_t>(buf0, int64_t(register_of(t_next)) - reach - 2);
    if (keep_from - buf0 > int64_t(1) << 16 && keep_from - buf0 > int64_t(buf.size()) / 2) {
      buf.erase(buf.begin(), buf.begin() + (keep_from - buf0));
      buf0 = keep_from;
    }
  }

  // Moves held soxr output to `out` up to librosa's length for the input so far.
  void soxr_release(std::vector<float>& out) {
    const int64_t limit = librosa_length(n_in, sr_in, sr_out);
    const int64_t k = std::min<int64_t>(int64_t(held.size()), limit - n_out);
    if (k <= 0) return;
    out.insert(out.end(), held.begin(), held.begin() + k);
    held.erase(held.begin(), held.begin() + k);
    n_out += k;
  }

  void soxr_run(const float* x, int64_t n) {
    const bool flush = x == nullptr;
    int64_t done = 0;
    for (;;) {
      const size_t cap = size_t(double(std::max<int64_t>(n - done, 0)) * ratio) + 4096;
      scratch.resize(cap);
      size_t idone = 0, odone = 0;
      soxr_error_t err = flush ? soxr_process(soxr, nullptr, 0, nullptr, scratch.data(), cap, &odone)
                               : soxr_process(soxr, x + done, size_t(n - done), &idone, scratch.data(), cap, &odone);
      if (err) fail("soxr", std::string("resampling failed: ") + soxr_strerror(err));
      held.insert(held.end(), scratch.begin(), scratch.begin() + long(odone));
      done += int64_t(idone);
      if (flush ? odone == 0 : (done >= n && odone < cap)) break;
    }
  }
};

StreamResampler::StreamResampler(int sr_in, int sr_out, Resampler r) : impl_(std::make_unique<Impl>()) {
  require(sr_in > 0 && sr_out > 0, "resample",
          "invalid sample rates " + std::to_string(sr_in) + " -> " + std::to_string(sr_out));
  Impl& m = *impl_;
  m.sr_in = sr_in;
  m.sr_out = sr_out;
  m.which = r;
  m.ratio = double(sr_out) / double(sr_in);
  if (sr_in == sr_out) return;
  if (r == Resampler::kSoxrHQ) {
    soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
    soxr_quality_spec_t q = soxr_quality_spec(SOXR_HQ, 0);
    soxr_error_t err = nullptr;
    m.soxr = soxr_create(double(sr_in), double(sr_out), 1, &err, &io, &q, nullptr);
    if (err || !m.soxr) fail("soxr", std::string("cannot create the resampler: ") + (err ? soxr_strerror(err) : "?"));
    return;
  }
  const SincFilter& f = resampy_filter(r);
  m.win = f.half_window;
  if (m.ratio < 1.0)
    for (double& w : m.win) w *= m.ratio;
  m.delta.assign(m.win.size(), 0.0);
  for (size_t j = 0; j + 1 < m.win.size(); ++j) m.delta[j] = m.win[j + 1] - m.win[j];
  m.precision = f.precision;
  m.scale = std::min(1.0, m.ratio);
  m.time_increment = 1.0 / m.ratio;
  m.reach = int64_t(m.win.size()) / int64_t(m.scale * m.precision) + 1;
}

StreamResampler::~StreamResampler() = default;

int64_t StreamResampler::samples_in() const { return impl_->n_in; }
int64_t StreamResampler::samples_out() const { return impl_->n_out; }

void StreamResampler::push(const float* x, int64_t n, std::vector<float>& out) {
  Impl& m = *impl_;
  require(!m.finished, "resample", "push after finish");
  if (n <= 0) return;
  m.n_in += n;
  if (m.sr_in == m.sr_out) {
    out.insert(out.end(), x, x + n);
    m.n_out += n;
  } else if (m.soxr) {
    m.soxr_run(x, n);
    m.soxr_release(out);
  } else {
    m.buf.insert(m.buf.end(), x, x + n);
    m.resampy_emit(false, out);
  }
}

void StreamResampler::finish(std::vector<float>& out) {
  Impl& m = *impl_;
  require(!m.finished, "resample", "finish called twice");
  m.finished = true;
  require(m.n_in > 0, "resample", "no samples to resample");
  if (m.sr_in == m.sr_out) return;
  if (m.soxr) {
    m.soxr_run(nullptr, 0);
    m.soxr_release(out);
  } else {
    m.resampy_emit(true, out);
  }
  // librosa's fix_length: resampy's own length is never above ceil(n · ratio); pad with zeros.
  const int64_t target = librosa_length(m.n_in, m.sr_in, m.sr_out);
  if (m.n_out < target) {
    out.resize(out.size() + size_t(target - m.n_out), 0.0f);
    m.n_out = target;
  }
}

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
  std::vector<float> y;
  y.reserve(size_t(librosa_length(n, sr_in, sr_out)));
  StreamResampler s(sr_in, sr_out, r);
  s.push(x, n, y);
  s.finish(y);
  return y;
}

}  // namespace ha2g

