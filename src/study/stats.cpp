// Mean ± CI, Wilcoxon signed-rank and Holm's adjustment (see stats.h).
#include "study/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "common/error.h"

namespace ha2g::study {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Continued fraction of the regularized incomplete beta function (modified Lentz).
double beta_cf(double a, double b, double x) {
  const double tiny = 1e-300, eps = 1e-15;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::abs(d) < tiny) d = tiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 1000; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
    d = 1 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < eps) break;
  }
  return h;
}

// I_x(a, b).
double incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
  // The fraction converges fast for x < (a+1)/(a+b+2); use the symmetry otherwise.
  if (x < (a + 1) / (a + b + 2)) return front * beta_cf(a, b, x) / a;
  return 1 - front * beta_cf(b, a, 1 - x) / b;
}

double normal_sf(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }
}  // namespace

double student_t_cdf(double t, double df) {
  require(df > 0, "statistics", "Student's t needs df > 0");
  const double tail = 0.5 * incomplete_beta(df / 2, 0.5, df / (df + t * t));  // P(T > |t|)
  return t >= 0 ? 1 - tail : tail;
}

double student_t_quantile(double p, double df) {
  require(p > 0 && p < 1 && df > 0, "statistics", "t quantile needs 0 < p < 1 and df > 0");
  if (p == 0.5) return 0;
  // The cdf is monotone: bisection on a bracket that is doubled until it holds the quantile.
  const double target = std::max(p, 1 - p);
  double lo = 0, hi = 1;
  while (student_t_cdf(hi, df) < target && hi < 1e300) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-15 * std::max(1.0, hi); ++i) {
    const double mid = 0.5 * (lo + hi);
    (student_t_cdf(mid, df) < target ? lo : hi) = mid;
  }
  const double q = 0.5 * (lo + hi);
  return p > 0.5 ? q : -q;
}

MeanCI mean_ci(const std::vector<double>& x, double level) {
  require(level > 0 && level < 1, "statistics", "confidence level must be in (0, 1)");
  MeanCI r;
  r.n = int64_t(x.size());
  if (x.empty()) {
    r.mean = r.sd = r.half = kNaN;
    return r;
  }
  r.mean = std::accumulate(x.begin(), x.end(), 0.0) / double(r.n);
  if (r.n < 2) {
    r.sd = r.half = kNaN;
    return r;
  }
  double ss = 0;
  for (double v : x) ss += (v - r.mean) * (v - r.mean);
  r.sd = std::sqrt(ss / double(r.n - 1));
  r.half = student_t_quantile(0.5 + level / 2, double(r.n - 1)) * r.sd / std::sqrt(double(r.n));
  return r;
}

WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& x, const std::vector<double>& y,
                                    const WilcoxonOptions& opt) {
  require(x.size() == y.size(), "wilcoxon", "the two samples are not paired (different sizes)");
  WilcoxonResult r;
  r.n_pairs = int64_t(x.size());
  std::vector<double> d;
  double sum = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double di = x[i] - y[i];
    require(std::isfinite(di), "wilcoxon", "non-finite value");
    sum += di;
    if (di == 0)
      ++r.n_zero;
    else
      d.push_back(di);
  }
  r.mean_diff = x.empty() ? kNaN : sum / double(x.size());
  r.n = int64_t(d.size());
  r.z = kNaN;
  if (d.empty()) {
    r.p = r.statistic = r.w_plus = r.w_minus = kNaN;
    return r;
  }
  // Mid-ranks of |d|; the tie term Σ(t³ − t) of the variance.
  std::vector<size_t> order(d.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return std::abs(d[a]) < std::abs(d[b]); });
  std::vector<double> rank(d.size());
  double tie_term = 0;
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && std::abs(d[order[j + 1]]) == std::abs(d[order[i]])) ++j;
    const double mid = 0.5 * double(i + j) + 1;  // ranks i+1 .. j+1
    for (size_t k = i; k <= j; ++k) rank[order[k]] = mid;
    const double t = double(j - i + 1);
    if (t > 1) {
      r.ties = true;
      tie_term += t * t * t - t;
    }
    i = j + 1;
  }
  for (size_t i = 0; i < d.size(); ++i) (d[i] > 0 ? r.w_plus : r.w_minus) += rank[i];
  r.statistic = std::min(r.w_plus, r.w_minus);
  const double n = double(r.n);
  if (!r.ties && r.n <= opt.exact_max_n) {
    // Exact null distribution of W+: the number of subsets of {1..n} with each rank sum (fits a double exactly).
    const int64_t max_sum = r.n * (r.n + 1) / 2;
    std::vector<double> count(size_t(max_sum + 1), 0.0);
    count[0] = 1;
    for (int64_t k = 1; k <= r.n; ++k)
      for (int64_t s = max_sum; s >= k; --s) count[size_t(s)] += count[size_t(s - k)];
    double below = 0;
    for (int64_t s = 0; s <= int64_t(r.statistic); ++s) below += count[size_t(s)];
    r.exact = true;
    r.p = std::min(1.0, 2 * below / std::ldexp(1.0, int(r.n)));
    return r;
  }
  const double mean = n * (n + 1) / 4;
  const double var = n * (n + 1) * (2 * n + 1) / 24 - tie_term / 48;
  r.z = var > 0 ? (r.statistic - mean) / std::sqrt(var) : 0;
  r.p = std::min(1.0, 2 * normal_sf(std::abs(r.z)));
  return r;
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < p.size(); ++i)
    if (!std::isnan(p[i])) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  std::vector<double> out(p.size(), kNaN);
  const double m = double(idx.size());
  double running = 0;  // step-down: adjusted values never decrease along the sorted order
  for (size_t k = 0; k < idx.size(); ++k) {
    running = std::max(running, std::min(1.0, (m - double(k)) * p[idx[k]]));
    out[idx[k]] = running;
  }
  return out;
}

}  // namespace ha2g::study
