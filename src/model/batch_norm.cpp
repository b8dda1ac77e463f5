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

void SyncableBatchNormImpl::reset() {
  const int64_t n = options.num_features();
  weight = register_parameter("weight", torch::ones({n}));
  bias = register_parameter("bias", torch::zeros({n}));
  running_mean = register_buffer("running_mean", torch::zeros({n}));
  running_var = register_buffer("running_var", torch::ones({n}));
  num_batches_tracked = register_buffer("num_batches_tracked", torch::tensor(int64_t(0), torch::kLong));
}

torch::Tensor SyncableBatchNormImpl::forward(const torch::Tensor& x) {
  if (dims_ == 1) {
    TORCH_CHECK(x.dim() == 2 || x.dim() == 3, "expected 2D or 3D input (got ", x.dim(), "D input)");
  } else {
    TORCH_CHECK(x.dim() == 4, "expected 4D input (got ", x.dim(), "D input)");
  }
  const auto& reduce = batch_stats_reducer();
  if (reduce && is_training())
    return synced_batch_norm(x, running_mean, running_var, num_batches_tracked, weight, bias, options.momentum(),
                             options.eps(), reduce);
  // As LibTorch's BatchNormImplBase::forward (momentum 0.1, running statistics tracked).
  double factor = options.momentum().value_or(0.0);
  if (is_training()) {
    num_batches_tracked += 1;
    if (!options.momentum()) factor = 1.0 / num_batches_tracked.item<double>();
  }
  return torch::nn::functional::detail::batch_norm(x, running_mean, running_var, weight, bias, is_training(), factor,
                                                   options.eps());
}

void SyncableBatchNormImpl::pretty_print(std::ostream& stream) const {
  stream << "ha2g::BatchNorm" << dims_ << "d(" << options.num_features() << ")";
}

}  // namespace ha2g
