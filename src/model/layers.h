// Small building blocks shared by the networks of model/ (internal to model/): a nestable Sequential and
// the published layer shorthands.
#pragma once
#include <torch/torch.h>

#include <string>

#include "common/error.h"

namespace ha2g {

// A torch::nn::Sequential with a plain Tensor → Tensor forward, so that Sequentials can nest (needed for the
// published layouts net.0.0, layer1.0 ... inside another Sequential).
struct ChainImpl : torch::nn::SequentialImpl {
  using SequentialImpl::SequentialImpl;
  torch::Tensor forward(torch::Tensor x) { return SequentialImpl::forward(std::move(x)); }
};
TORCH_MODULE(Chain);

inline torch::nn::Conv1d conv1d(int64_t in, int64_t out, int64_t k, int64_t stride = 1) {
  return torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, k).stride(stride));
}
inline torch::nn::LeakyReLU lrelu(double slope) {
  return torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(slope));
}

// Error naming `what` unless p is (B, frames, dim).
inline void check_poses(const torch::Tensor& p, int64_t frames, int64_t dim, const char* what) {
  require(p.defined() && p.dim() == 3 && p.size(1) == frames && p.size(2) == dim, what,
          "expected (B, " + std::to_string(frames) + ", " + std::to_string(dim) + ") poses, got " +
              (p.defined() ? shape_str(p.sizes().vec()) : std::string("nothing")));
}

}  // namespace ha2g
