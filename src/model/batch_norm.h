// BatchNorm layers that can take their batch statistics over several training processes (--sync-bn).
// Same parameters, buffers and names as torch::nn::BatchNorm1d/2d (weights map 1:1); without a reducer
// installed they are exactly LibTorch's layers (per-process statistics, the published behaviour). Named
// layers call batch_norm(*bn, x); layers inside Sequentials are ha2g::BatchNorm1d/2d.
#pragma once
#include <torch/torch.h>

#include <functional>

namespace ha2g {

// Sums a tensor over all processes, differentiably (its backward sums the gradients over processes too).
// Installed by the distributed trainer for --sync-bn; empty = per-process batch statistics.
using BatchStatsReducer = std::function<torch::Tensor(const torch::Tensor&)>;
void set_batch_stats_reducer(BatchStatsReducer reducer);
const BatchStatsReducer& batch_stats_reducer();

// Training-mode batch norm over the statistics of every process's batch: mean first, then the variance
// around it (two reductions, as accurate as one process's), running statistics updated as LibTorch does.
torch::Tensor synced_batch_norm(const torch::Tensor& x, torch::Tensor& running_mean, torch::Tensor& running_var,
                                torch::Tensor& num_batches_tracked, const torch::Tensor& weight,
                                const torch::Tensor& bias, c10::optional<double> momentum, double eps,
                                const BatchStatsReducer& reduce);

// A BatchNorm layer's forward: LibTorch's own unless a reducer is installed and the layer is training.
template <class BN>
torch::Tensor batch_norm(BN& bn, const torch::Tensor& x) {
  const auto& reduce = batch_stats_reducer();
  if (!reduce || !bn.is_training() || !bn.options.track_running_stats()) return bn.forward(x);
  return synced_batch_norm(x, bn.running_mean, bn.running_var, bn.num_batches_tracked, bn.weight, bn.bias,
                           bn.options.momentum(), bn.options.eps(), reduce);
}

// BatchNorm for layers inside Sequentials (whose forward is the module's own): LibTorch's BatchNorm1d/2d
// computation and parameter/buffer names, written out because LibTorch does not export the template base
// a subclass of its BatchNorm modules would need.
class SyncableBatchNormImpl : public torch::nn::Cloneable<SyncableBatchNormImpl> {
 public:
  SyncableBatchNormImpl(int64_t num_features, int dims) : options(num_features), dims_(dims) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  void pretty_print(std::ostream& stream) const override;
  torch::nn::BatchNormOptions options;
  torch::Tensor weight, bias, running_mean, running_var, num_batches_tracked;

 private:
  int dims_;
};
TORCH_MODULE(SyncableBatchNorm);

inline SyncableBatchNorm BatchNorm1d(int64_t n) { return SyncableBatchNorm(n, 1); }
inline SyncableBatchNorm BatchNorm2d(int64_t n) { return SyncableBatchNorm(n, 2); }

}  // namespace ha2g
