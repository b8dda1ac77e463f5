// Chain: a torch::nn::Sequential with a plain Tensor → Tensor forward, so that Sequentials can nest
// (needed for the published layouts net.0.0, layer1.0 ... inside another Sequential). Internal to model/.
#pragma once
#include <torch/torch.h>

namespace ha2g {
struct ChainImpl : torch::nn::SequentialImpl {
  using SequentialImpl::SequentialImpl;
  torch::Tensor forward(torch::Tensor x) { return SequentialImpl::forward(std::move(x)); }
};
TORCH_MODULE(Chain);
}  // namespace ha2g
