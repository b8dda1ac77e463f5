// Discriminator D (DESIGN §6.5, published Hierarchical_ConvDiscriminator) on the last level's output.
#pragma once
#include <torch/torch.h>

#include "model/gru.h"

namespace ha2g {

struct DiscriminatorOptions {
  explicit DiscriminatorOptions(int64_t input_size) : input_size_(input_size) {}
  TORCH_ARG(int64_t, input_size);        // pose_dim (126 or 27)
  TORCH_ARG(int64_t, n_frames) = 34;     // out2 = Linear(n_frames − 6, 1)
  TORCH_ARG(int64_t, hidden_size) = 64;
  TORCH_ARG(int64_t, n_layers) = 4;
  TORCH_ARG(double, gru_dropout) = 0.3;  // hard-coded in the published class
};

struct DiscriminatorImpl : torch::nn::Module {
  explicit DiscriminatorImpl(const DiscriminatorOptions& o);
  // (B, n_frames, input_size) → (B, 1) probabilities. `logit` / `pre_conv` receive intermediates if given.
  torch::Tensor forward(const torch::Tensor& poses, torch::Tensor* logit = nullptr, torch::Tensor* pre_conv = nullptr);
  DiscriminatorOptions options;
  GruBackend gru_backend = GruBackend::Auto;
  torch::nn::Sequential pre_conv{nullptr};  // Conv1d, BN, LReLU, Conv1d, BN, LReLU, Conv1d
  torch::nn::GRU gru{nullptr};
  torch::nn::Linear out{nullptr}, out2{nullptr};
};
TORCH_MODULE(Discriminator);

}  // namespace ha2g
