// Fréchet distance, feature distance and Diversity (see metrics.h).
#include "eval/metrics.h"

#include <cmath>
#include <limits>
#include <random>

#include "common/error.h"

namespace ha2g::eval {
namespace {

torch::Tensor as_f64(const torch::Tensor& t) { return t.detach().to(torch::kCPU, torch::kFloat64).contiguous(); }

void require_features(const torch::Tensor& f, const std::string& what) {
  require(f.defined(), what, "no features");
  require(f.dim() == 2, what, "expected (N, D) features, got shape " + shape_str(f.sizes().vec()));
  require(f.is_floating_point(), what, "features must be floating point");
  require(f.size(1) >= 1, what, "features have no dimensions");
}

bool all_finite(const torch::Tensor& t) { return torch::isfinite(t).all().item<bool>(); }

struct SqrtTrace {
  bool ok = false;
  double tr = 0, max_imag = 0;
};

// tr sqrtm(S1 S2) via the symmetric form S1^½ S2 S1^½ (its eigenvalues are those of S1 S2).
SqrtTrace sqrt_trace(const torch::Tensor& s1, const torch::Tensor& s2) {
  SqrtTrace r;
  if (!all_finite(s1) || !all_finite(s2)) return r;
  try {
    auto sym1 = 0.5 * (s1 + s1.t());
    auto [w, v] = torch::linalg_eigh(sym1, "L");
    // S1 is PSD; negative eigenvalues are rounding and do not belong in its square root.
    auto half = (v * w.clamp_min(0).sqrt().unsqueeze(0)).mm(v.t());
    auto m = half.mm(s2).mm(half);
    m = 0.5 * (m + m.t());
    auto [lam, u] = torch::linalg_eigh(m, "L");
    auto tr = lam.clamp_min(0).sqrt().sum().item<double>();
    // sqrtm(M) = U diag(√λ) Uᵀ: a negative λ contributes i·√|λ| to the diagonal through U².
    auto imag_diag = (u * u).mv((-lam).clamp_min(0).sqrt());
    double mi = imag_diag.numel() ? imag_diag.abs().max().item<double>() : 0.0;
    if (!std::isfinite(tr) || !std::isfinite(mi)) return r;
    r.ok = true;
    r.tr = tr;
    r.max_imag = mi;
  } catch (const c10::Error&) {
    // LAPACK did not converge: treated like a non-finite result (retry / failure value).
  }
  return r;
}

// Uniform integer in [0, n) from a 64-bit engine, without modulo bias and independent of the C++
// library's distribution implementation (so results are the same on every platform).
uint64_t uniform_below(std::mt19937_64& rng, uint64_t n) {
  const uint64_t max = std::numeric_limits<uint64_t>::max();
  const uint64_t limit = max - (max % n + 1) % n;  // largest multiple of n, minus 1
  uint64_t x;
  do {
    x = rng();
  } while (x > limit);
  return x % n;
}

std::mt19937_64 make_rng(uint64_t seed, uint64_t stream) {
  std::seed_seq seq{uint32_t(seed & 0xffffffffu), uint32_t(seed >> 32), uint32_t(stream & 0xffffffffu),
                    uint32_t(stream >> 32), 0x68613267u /* "ha2g" */};
  return std::mt19937_64(seq);
}

}  // namespace

FeatureStats feature_stats(const torch::Tensor& features, const std::string& what) {
  require_features(features, what);
  const int64_t n = features.size(0);
  require(n >= 2, what, "need at least 2 samples for a covariance, got " + std::to_string(n));
  FeatureStats s;
  auto x = as_f64(features);
  s.n = n;
  s.mu = x.mean(0);
  auto xc = x - s.mu.unsqueeze(0);
  s.sigma = xc.t().mm(xc) / double(n - 1);
  return s;
}

FrechetResult frechet_distance(const FeatureStats& a, const FeatureStats& b, const FrechetOptions& opt) {
  require(a.mu.defined() && b.mu.defined() && a.sigma.defined() && b.sigma.defined(), "frechet",
          "missing statistics");
  const int64_t d = a.mu.numel();
  require(b.mu.numel() == d, "frechet",
          "feature dimensions differ: " + std::to_string(d) + " vs " + std::to_string(b.mu.numel()));
  require(a.sigma.dim() == 2 && a.sigma.size(0) == d && a.sigma.size(1) == d && b.sigma.dim() == 2 &&
              b.sigma.size(0) == d && b.sigma.size(1) == d,
          "frechet", "covariance shapes do not match the means");
  FrechetResult r;
  auto mu1 = as_f64(a.mu), mu2 = as_f64(b.mu), s1 = as_f64(a.sigma), s2 = as_f64(b.sigma);
  auto diff = mu1 - mu2;
  r.mean_term = diff.dot(diff).item<double>();
  r.trace_term = s1.trace().item<double>() + s2.trace().item<double>();

  SqrtTrace st = sqrt_trace(s1, s2);
  if (!st.ok) {
    // Published: "fid calculation produces singular product; adding eps to diagonal of cov estimates".
    r.retried = true;
    r.note = "square root not finite; retried with " + std::to_string(opt.retry_eps) + "·I added";
    auto off = torch::eye(d, torch::kFloat64) * opt.retry_eps;
    st = sqrt_trace(s1 + off, s2 + off);
  }
  if (!st.ok || !std::isfinite(r.mean_term) || !std::isfinite(r.trace_term)) {
    r.failed = true;
    r.value = opt.failure_value;
    r.note = "non-finite statistics (features contain NaN/Inf?); reporting the failure value";
    return r;
  }
  r.tr_sqrt = st.tr;
  r.max_imag = st.max_imag;
  if (st.max_imag > opt.imag_tolerance) {
    r.failed = true;
    r.value = opt.failure_value;
    r.note = "square root has an imaginary diagonal component " + std::to_string(st.max_imag) +
             " > " + std::to_string(opt.imag_tolerance) + "; reporting the failure value (published rule)";
    return r;
  }
  r.value = r.mean_term + r.trace_term - 2.0 * r.tr_sqrt;
  return r;
}

FrechetResult frechet_distance(const torch::Tensor& generated, const torch::Tensor& real, const FrechetOptions& opt) {
  require_features(generated, "generated features");
  require_features(real, "real features");
  require(generated.size(1) == real.size(1), "frechet",
          "feature dimensions differ: generated " + std::to_string(generated.size(1)) + ", real " +
              std::to_string(real.size(1)));
  return frechet_distance(feature_stats(generated, "generated features"), feature_stats(real, "real features"), opt);
}

double feature_distance(const torch::Tensor& real, const torch::Tensor& generated) {
  require_features(real, "real features");
  require_features(generated, "generated features");
  require(real.sizes() == generated.sizes(), "feature distance",
          "real " + shape_str(real.sizes().vec()) + " and generated " + shape_str(generated.sizes().vec()) +
              " features differ in shape");
  require(real.size(0) >= 1, "feature distance", "no samples");
  return (as_f64(real) - as_f64(generated)).abs().sum(1).mean().item<double>();
}

double diversity_batch_pairs(const std::vector<torch::Tensor>& batches, const std::vector<int64_t>& perm,
                             int64_t max_batches) {
  const int64_t n = int64_t(batches.size());
  require(n >= 1, "diversity", "no feature batches");
  require(int64_t(perm.size()) == n, "diversity",
          "permutation has " + std::to_string(perm.size()) + " entries for " + std::to_string(n) + " batches");
  std::vector<bool> seen(static_cast<size_t>(n), false);
  for (int64_t p : perm) {
    require(p >= 0 && p < n && !seen[size_t(p)], "diversity", "not a permutation of the batch indices");
    seen[size_t(p)] = true;
  }
  for (const auto& b : batches) require_features(b, "diversity batch");
  const int64_t k = std::min(n, max_batches);
  std::vector<torch::Tensor> a, b;
  for (int64_t i = 0; i < k; ++i) {
    a.push_back(as_f64(batches[size_t(i)]));
    b.push_back(as_f64(batches[size_t(perm[size_t(i)])]));
  }
  auto f1 = torch::cat(a, 0), f2 = torch::cat(b, 0);
  require(f1.sizes() == f2.sizes(), "diversity",
          "batches of different sizes cannot be paired row by row (" + shape_str(f1.sizes().vec()) + " vs " +
              shape_str(f2.sizes().vec()) + ")");
  require(f1.size(0) >= 1, "diversity", "no samples");
  return (f1 - f2).abs().sum(1).mean().item<double>();
}

double diversity_batch_pairs(const std::vector<torch::Tensor>& batches, uint64_t seed, int64_t max_batches) {
  const int64_t n = int64_t(batches.size());
  require(n >= 1, "diversity", "no feature batches");
  std::vector<int64_t> perm(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) perm[size_t(i)] = i;
  auto rng = make_rng(seed, 0xba7c4);
  for (int64_t i = n - 1; i > 0; --i) std::swap(perm[size_t(i)], perm[uniform_below(rng, uint64_t(i + 1))]);
  return diversity_batch_pairs(batches, perm, max_batches);
}

DiversityResult diversity_random_pairs(const torch::Tensor& features, int64_t pairs, int64_t groups, uint64_t seed) {
  require_features(features, "diversity features");
  const int64_t n = features.size(0);
  require(n >= 2, "diversity", "need at least 2 generated samples, got " + std::to_string(n));
  require(pairs >= 1, "diversity", "number of pairs must be ≥ 1");
  require(groups >= 1, "diversity", "number of groups (seeds) must be ≥ 1");
  auto x = as_f64(features);
  DiversityResult r;
  r.pairs = pairs;
  for (int64_t g = 0; g < groups; ++g) {
    auto rng = make_rng(seed, uint64_t(g));
    std::vector<int64_t> ia(static_cast<size_t>(pairs)), ib(static_cast<size_t>(pairs));
    for (int64_t p = 0; p < pairs; ++p) {
      auto i = int64_t(uniform_below(rng, uint64_t(n)));
      auto j = int64_t(uniform_below(rng, uint64_t(n - 1)));
      if (j >= i) ++j;  // j uniform over the other n−1 samples
      ia[size_t(p)] = i;
      ib[size_t(p)] = j;
    }
    auto d = (x.index_select(0, torch::tensor(ia)) - x.index_select(0, torch::tensor(ib))).abs().sum(1).mean();
    r.per_group.push_back(d.item<double>());
  }
  double s = 0;
  for (double v : r.per_group) s += v;
  r.mean = s / double(groups);
  if (groups > 1) {
    double ss = 0;
    for (double v : r.per_group) ss += (v - r.mean) * (v - r.mean);
    r.std = std::sqrt(ss / double(groups - 1));
  }
  return r;
}

}  // namespace ha2g::eval
