// Cross-process batch statistics for the BatchNorm layers (see batch_norm.h).
#include "model/batch_norm.h"

namespace ha2g {
namespace {
BatchStatsReducer& reducer_slot() {
  static BatchStatsReducer r;
  return r;
}
}  // namespace

void set_batch_stats_reducer(BatchStatsReducer reducer) { reducer_slot() = std::move(reducer); }
const BatchStatsReducer& batch_stats_reducer() { return reducer_slot(); }

torch::Tensor synced_batch_norm(const torch::Tensor& x, torch::Tensor& running_mean, torch::Tensor& running_var,
                                torch::Tensor& num_batches_tracked, const torch::Tensor& weight,
                                const torch::Tensor& bias, c10::optional<double> momentum, double eps,
                                const BatchStatsReducer& reduce) {
  const int64_t C = x.size(1);
  std::vector<int64_t> dims{0};
  for (int64_t d = 2; d < x.dim(); ++d) dims.push_back(d);
  std::vector<int64_t> bshape(size_t(x.dim()), 1);
  bshape[1] = C;
  const double local_n = double(x.numel() / std::max<int64_t>(C, 1));
  // Pass 1: Σx and the count over every process; pass 2: Σ(x − mean)² around the global mean.
  auto s1 = reduce(torch::cat({x.sum(dims), torch::full({1}, local_n, x.options())}));
  const double n = s1[C].item<double>();
  TORCH_CHECK(n > 1, "synchronized batch norm needs more than one value per channel over all processes");
  auto mean = s1.narrow(0, 0, C) / n;
  auto xc = x - mean.view(bshape);
  auto var = reduce((xc * xc).sum(dims)) / n;  // biased, as the normalization uses
  auto y = xc * torch::rsqrt(var + eps).view(bshape);
  if (weight.defined()) y = y * weight.view(bshape) + bias.view(bshape);
  {
    torch::NoGradGuard ng;
    double factor = momentum ? *momentum : 0.0;
    if (num_batches_tracked.defined()) {
      num_batches_tracked += 1;
      if (!momentum) factor = 1.0 / num_batches_tracked.item<double>();
    }
    running_mean.mul_(1 - factor).add_(mean.detach(), factor);
    running_var.mul_(1 - factor).add_(var.detach() * (n / (n - 1)), factor);
  }
  return y;
}

}  // namespace ha2g
