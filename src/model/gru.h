// GRU execution: LibTorch's stock torch::nn::GRU, or our fast inference path (input projections of all
// frames in one matmul per layer and direction, then the recurrence with the gates fused in one pass).
#pragma once
#include <torch/torch.h>

namespace ha2g {

enum class GruBackend {
  Auto,   // fast path when the module is in eval mode and no gradient is recorded (InferenceMode/NoGrad)
  Stock,  // always torch::nn::GRU
  Fast,   // always the fast path (Error when the module is training or gradients are required)
};

// Runs a batch_first GRU with zero initial state and returns its full output (B, T, dirs·H).
// The fast path reproduces torch's gate layout (r, z, n) and arithmetic; between layers it applies no
// dropout (inference only). Works on any device (the fused gate loop is used on CPU float32, plain tensor
// ops elsewhere).
torch::Tensor run_gru(torch::nn::GRU& gru, const torch::Tensor& x, GruBackend backend = GruBackend::Auto);

// The fast path alone (no mode checks); exposed for tests and benchmarks.
torch::Tensor fast_gru_forward(torch::nn::GRU& gru, const torch::Tensor& x);

// Whether this build runs the two directions of a layer on two threads (gru.cpp compiled with OpenMP).
bool fast_gru_directions_in_parallel();

// Sum of the two directions of a bidirectional GRU output: out[..., :H] + out[..., H:].
torch::Tensor sum_directions(const torch::Tensor& out, int64_t hidden);

}  // namespace ha2g
