// Statistics of a user study: mean ± confidence interval (Student's t) and the Wilcoxon signed-rank test
// (exact for small samples without ties, else the normal approximation with the tie correction), and
// Holm's step-down adjustment of a family of p-values.
#pragma once
#include <cstdint>
#include <vector>

namespace ha2g::study {

// Quantile of Student's t distribution with `df` > 0 degrees of freedom, p in (0, 1).
double student_t_quantile(double p, double df);
// P(T ≤ t) for Student's t with `df` degrees of freedom.
double student_t_cdf(double t, double df);

struct MeanCI {
  int64_t n = 0;
  double mean = 0, sd = 0;  // sd with n − 1 (NaN for n < 2)
  double half = 0;          // half width: t_{(1+level)/2, n−1} · sd / √n (NaN for n < 2)
  double low() const { return mean - half; }
  double high() const { return mean + half; }
};
// Mean and the two-sided `level` confidence interval of the mean. n = 0: mean NaN.
MeanCI mean_ci(const std::vector<double>& x, double level = 0.95);

struct WilcoxonOptions {
  int64_t exact_max_n = 50;  // exact null distribution up to this many non-zero differences (and no ties)
};
struct WilcoxonResult {
  int64_t n_pairs = 0;   // pairs given
  int64_t n_zero = 0;    // zero differences, dropped before ranking (Wilcox's method, scipy's default)
  int64_t n = 0;         // non-zero differences ranked
  bool ties = false;     // some |differences| are tied (mid-ranks, variance corrected)
  bool exact = false;    // p from the exact null distribution (else the normal approximation)
  double w_plus = 0, w_minus = 0;  // rank sums of the positive and negative differences (NaN for n = 0)
  double statistic = 0;  // min(W+, W−), scipy's two-sided statistic
  double z = 0;          // (statistic − n(n+1)/4) / σ, no continuity correction (NaN when exact or n = 0)
  double p = 0;          // two-sided; NaN when every difference is zero
  double mean_diff = 0;  // mean of x − y over all pairs
};
// Paired test of x against y (equal sizes; Error otherwise). Two-sided.
WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& x, const std::vector<double>& y,
                                    const WilcoxonOptions& opt = {});

// Holm–Bonferroni adjusted p-values, in the input's order; NaN entries stay NaN and are not counted.
std::vector<double> holm_adjust(const std::vector<double>& p);

}  // namespace ha2g::study
