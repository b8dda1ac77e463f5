// Feature-space metrics of DESIGN §9/§14: Fréchet (Gesture) Distance, the real↔generated feature
// distance, and Diversity (seed §7.3 random pairs, and the published batch pairing).
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ha2g::eval {

// Mean and sample covariance (N−1) of a feature set, both float64 (np.mean / np.cov(rowvar=False)).
struct FeatureStats {
  torch::Tensor mu;     // (D,) float64
  torch::Tensor sigma;  // (D, D) float64
  int64_t n = 0;        // number of samples
};

// (N, D) features (any floating dtype) → statistics. Error when N < 2 or the tensor is not 2-D.
FeatureStats feature_stats(const torch::Tensor& features, const std::string& what = "features");

struct FrechetOptions {
  double retry_eps = 1e-6;        // added to both diagonals when the first attempt is not finite
  double imag_tolerance = 1e-3;   // |imaginary diagonal of sqrtm| above this → failure value (published)
  double failure_value = 1e10;    // what the published code reports when sqrtm is not (nearly) real
};

struct FrechetResult {
  double value = 0;       // ‖μ1−μ2‖² + tr S1 + tr S2 − 2 tr sqrtm(S1 S2); failure_value when failed
  double mean_term = 0;   // ‖μ1−μ2‖²
  double trace_term = 0;  // tr S1 + tr S2
  double tr_sqrt = 0;     // trace of the real part of sqrtm(S1 S2)
  double max_imag = 0;    // largest |imaginary diagonal| of the square root (0 for a PSD product)
  bool retried = false;   // the 1e-6·I retry was needed
  bool failed = false;    // value is failure_value (see note)
  std::string note;       // why it retried or failed ("" when neither)
};

// Fréchet distance between two Gaussians. The square root is taken symmetrically in float64:
// tr sqrtm(S1 S2) = tr sqrtm(S1^½ S2 S1^½) with S1^½ from an eigendecomposition of S1 — the same value as
// scipy's sqrtm of the (non-symmetric) product, but stable for singular covariances (N ≤ D). Negative
// eigenvalues (rounding) contribute to the imaginary part only, as in scipy. Never returns NaN: a result
// that stays non-finite after the retry, or an imaginary diagonal above the tolerance, is `failed` with
// `value = failure_value`. Error when the dimensions differ.
FrechetResult frechet_distance(const FeatureStats& a, const FeatureStats& b, const FrechetOptions& opt = {});
// FGD of generated vs real features (A = generated, B = real, as the published get_scores).
FrechetResult frechet_distance(const torch::Tensor& generated, const torch::Tensor& real,
                               const FrechetOptions& opt = {});

// Mean over rows of Σ_d |real_i − generated_i| (the published `feat_dist`); same shapes required.
double feature_distance(const torch::Tensor& real, const torch::Tensor& generated);

// Published Diversity (EmbeddingSpaceEvaluator.get_diversity_scores): `batches` are the per-batch feature
// blocks (b_k, D) in push order; feat1 = the first ≤ 500 batches stacked, feat2 = the batches in
// `perm` order (first ≤ 500) stacked; score = mean over rows of Σ_d |feat1 − feat2|. A batch can meet
// itself. Error when the stacked sizes differ (the published code would crash) or perm is not a permutation.
double diversity_batch_pairs(const std::vector<torch::Tensor>& batches, const std::vector<int64_t>& perm,
                             int64_t max_batches = 500);
// The same with the permutation drawn by torch::randperm from a generator seeded with `seed`.
double diversity_batch_pairs(const std::vector<torch::Tensor>& batches, uint64_t seed, int64_t max_batches = 500);

struct DiversityResult {
  double mean = 0, std = 0;        // over the groups; std is the sample std (n−1; 0 for one group)
  std::vector<double> per_group;   // one value per seed
  int64_t pairs = 0;               // pairs per group
};

// Seed §7.3 Diversity: in each of `groups` groups (seeds seed, seed+1, …) draw `pairs` random pairs (i, j),
// i ≠ j, uniformly from the N samples (with replacement across pairs) and average Σ_d |f_i − f_j|.
// The random draws use a fixed, platform-independent generator (mt19937_64 + rejection sampling).
// Error when N < 2, pairs < 1 or groups < 1.
DiversityResult diversity_random_pairs(const torch::Tensor& features, int64_t pairs = 500, int64_t groups = 10,
                                       uint64_t seed = 0);

}  // namespace ha2g::eval
