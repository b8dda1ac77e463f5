// One training iteration of the Attention Seq2Seq baseline (published train_eval/train_seq2seq.py:
// train_iter_seq2seq): custom_loss (weighted MSE + continuity + "motion variance"), backward,
// clip_grad_norm_(5), Adam step.
#pragma once
#include <torch/torch.h>

#include <map>
#include <string>

#include "baselines/seq2seq.h"

namespace ha2g::train {

struct Seq2SeqLossWeights {
  double regression = 250.0;  // loss_regression_weight (× MSE)
  double continuity = 0.1;    // loss_kld_weight (published reuse of the key)
  double variance = 25.0;     // loss_reg_weight
};

struct Seq2SeqLoss {
  torch::Tensor mse, cont, var, total;  // weighted terms, total = mse + cont + var
};
// Published custom_loss on (B, T, D): mse = w·mse(out, target); cont = w·Σ_t |out_t − out_{t−1}| / numel;
// var = −w·Σ ‖out‖₂ over the TIME axis / numel.
Seq2SeqLoss seq2seq_loss(const torch::Tensor& out, const torch::Tensor& target, const Seq2SeqLossWeights& w);

struct Seq2SeqStepResult {
  std::map<std::string, double> ret;  // {"loss"}
  Seq2SeqLoss loss;                   // detached
  torch::Tensor out;                  // (B, T, D) train-mode forward (detached)
  torch::Tensor total_norm, clip_coef;  // of the gradient clipping
  std::map<std::string, torch::Tensor> raw_grads;  // capture_raw_grads: gradients before clipping
};

// Runs one iteration (the caller puts the net in train mode). max_norm ≤ 0 disables clipping.
Seq2SeqStepResult train_step_seq2seq(Seq2SeqNet& net, torch::optim::Adam& opt, const torch::Tensor& text,
                                     const torch::Tensor& lengths, const torch::Tensor& target,
                                     const Seq2SeqLossWeights& w, double max_norm = 5.0, bool capture_raw_grads = false);

// torch.nn.utils.clip_grad_norm_ (2-norm, torch 1.13 arithmetic): total = ‖(‖g_i‖)_i‖, coef =
// clamp(max_norm / (total + 1e-6), max = 1), every gradient × coef. Returns {total, coef}.
std::pair<torch::Tensor, torch::Tensor> clip_grad_norm(const std::vector<torch::Tensor>& params, double max_norm);

}  // namespace ha2g::train
