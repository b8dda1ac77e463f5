// TextEncoderTCN (DESIGN §6.2): word embedding → causal weight-normed temporal conv net → Linear(→32).
// Parameter names are the published state-dict names (embedding.weight, tcn.network.<i>.conv1.weight_g ...).
#pragma once
#include <torch/torch.h>

namespace ha2g {

// Conv1d with weight normalisation: stores weight_g (C_out,1,1) and weight_v (C_out,C_in,k); the effective
// weight is g · v / ‖v‖ with the norm per output channel over the other dims (torch.nn.utils.weight_norm).
struct WeightNormConv1dOptions {
  WeightNormConv1dOptions(int64_t in, int64_t out, int64_t kernel) : in_channels_(in), out_channels_(out), kernel_size_(kernel) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, out_channels);
  TORCH_ARG(int64_t, kernel_size);
  TORCH_ARG(int64_t, dilation) = 1;
  TORCH_ARG(int64_t, padding) = 0;
};
struct WeightNormConv1dImpl : torch::nn::Module {
  explicit WeightNormConv1dImpl(const WeightNormConv1dOptions& o);
  void reset() {}
  torch::Tensor weight() const;  // g · v / ‖v‖
  torch::Tensor forward(const torch::Tensor& x);
  WeightNormConv1dOptions options;
  torch::Tensor weight_g, weight_v, bias;
};
TORCH_MODULE(WeightNormConv1d);

// One residual block: conv1 → chomp → ReLU → dropout → conv2 → chomp → ReLU → dropout, + residual → ReLU.
struct TemporalBlockImpl : torch::nn::Module {
  TemporalBlockImpl(int64_t in, int64_t out, int64_t kernel, int64_t dilation, double dropout);
  torch::Tensor forward(const torch::Tensor& x);  // (B, C_in, T) → (B, C_out, T)
  WeightNormConv1d conv1{nullptr}, conv2{nullptr};
  torch::nn::Conv1d downsample{nullptr};  // only when in != out
  torch::nn::Dropout dropout1{nullptr}, dropout2{nullptr};
  int64_t chomp = 0;
};
TORCH_MODULE(TemporalBlock);

struct TextEncoderTCNOptions {
  TextEncoderTCNOptions(int64_t n_words, int64_t hidden_size, int64_t n_layers)
      : n_words_(n_words), hidden_size_(hidden_size), n_layers_(n_layers) {}
  TORCH_ARG(int64_t, n_words);
  TORCH_ARG(int64_t, hidden_size);   // channels of every block ([hidden_size] * n_layers)
  TORCH_ARG(int64_t, n_layers);      // blocks; dilation 2^i
  TORCH_ARG(int64_t, embed_size) = 300;
  TORCH_ARG(int64_t, kernel_size) = 2;
  TORCH_ARG(double, dropout) = 0.3;      // blocks (published: args.dropout_prob)
  TORCH_ARG(double, emb_dropout) = 0.1;  // hard-coded 0.1 in the published class
  TORCH_ARG(int64_t, out_size) = 32;
};

struct TextEncoderTCNImpl : torch::nn::Module {
  explicit TextEncoderTCNImpl(const TextEncoderTCNOptions& o);
  // (B, T) int64 word indices → (B, T, out_size). Indices outside [0, n_words) → Error.
  torch::Tensor forward(const torch::Tensor& text);
  // (B, T) → (B, hidden, T): the TCN output before the decoder (debug / parity).
  torch::Tensor forward_tcn(const torch::Tensor& text);
  TextEncoderTCNOptions options;
  torch::nn::Embedding embedding{nullptr};
  std::shared_ptr<torch::nn::Module> tcn;   // holds "network"
  torch::nn::ModuleList network{nullptr};   // TemporalBlock × n_layers  (tcn.network.<i>)
  torch::nn::Linear decoder{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(TextEncoderTCN);

}  // namespace ha2g
