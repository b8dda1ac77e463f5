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

// For BatchNorm layers inside Sequentials (whose forward is the module's own).
template <class Base>
class SyncableBatchNormImpl : public Base {
 public:
  using Base::Base;
  torch::Tensor forward(const torch::Tensor& x) { return batch_norm(static_cast<Base&>(*this), x); }
};

class BatchNorm1dImpl : public SyncableBatchNormImpl<torch::nn::BatchNorm1dImpl> {
 public:
  using SyncableBatchNormImpl<torch::nn::BatchNorm1dImpl>::SyncableBatchNormImpl;
};
class BatchNorm2dImpl : public SyncableBatchNormImpl<torch::nn::BatchNorm2dImpl> {
 public:
  using SyncableBatchNormImpl<torch::nn::BatchNorm2dImpl>::SyncableBatchNormImpl;
};
TORCH_MODULE(BatchNorm1d);
TORCH_MODULE(BatchNorm2d);

}  // namespace ha2g
