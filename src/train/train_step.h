// One HA2G training iteration (published train_iter_hierarchy_expressive / train_iter_hierarchy): the
// discriminator step (after warm-up) followed by the generator step with every loss term, and the eight
// Adam optimizers. All random draws (VAE epsilons, the speaker shuffle) can be injected for parity.
#pragma once
#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "model/config.h"
#include "model/ha2g_model.h"

namespace ha2g::train {

// The published optimizer set: one Adam per generator level, one for the audio encoder, one for the
// contrastive text encoder (lr = learning_rate), and one for the discriminator (lr = learning_rate ·
// discriminator_lr_weight); betas (adam_beta1, adam_beta2), eps 1e-8, no weight decay.
struct Optimizers {
  std::vector<std::unique_ptr<torch::optim::Adam>> gen;  // per level
  std::unique_ptr<torch::optim::Adam> audio, text, dis;
  // (name, optimizer) in a fixed order: g1..gL, audio, text, dis — the names used in checkpoints.
  std::vector<std::pair<std::string, torch::optim::Adam*>> all();
};
Optimizers make_optimizers(HA2GModel& model, const ModelConfig& cfg);

// One batch. Optional members left undefined/empty are drawn inside (torch's global generator).
struct StepInputs {
  torch::Tensor spec;    // (B, 128, 70) log-mel dB
  torch::Tensor text;    // (B, 34) int64 word slots
  torch::Tensor target;  // (B, 34, pose_dim) normalized dir vecs
  torch::Tensor vid;     // (B,) int64 speaker ids
  torch::Tensor ref_frames;                  // identity: frames only (may be undefined)
  std::vector<torch::Tensor> eps_dstep, eps_gstep, eps_rand;  // per level (B, z_size)
  torch::Tensor randperm;                    // (B,) permutation for the shuffled speakers
  torch::Tensor rand_vids;                   // (B,) the shuffled speakers themselves (overrides randperm;
                                             // data-parallel: a permutation of the global batch)
};

struct StepOptions {
  int64_t epoch = 0;          // 0-based; the D step and the GAN term run iff epoch > loss_warmup
  bool capture_d_grads = false;  // keep copies of the D-step gradients (parity; they are overwritten later)
  bool keep_outputs = false;     // keep the cascades' outputs and audio features in the result
  // Skeleton for the physical loss (mean_dir_vec the data was normalized with, angle statistics);
  // nullptr = the config's skeleton tables (published constants).
  const Skeleton* skeleton = nullptr;
  // Data-parallel hooks around each backward pass: phase "dis" (D step) or "gen" (G step), so the
  // gradients of the optimizers about to step can be all-reduced (train/distributed.h GradReducer).
  std::function<void(const char* phase)> before_backward, after_backward;
};

struct StepResult {
  // The published return dict: weighted terms (loss = regression, KLD, DIV_REG, gen, dis, c_pos, c_neg,
  // phy), only those the published code reports in this configuration.
  std::map<std::string, double> ret;
  // Unweighted terms (detached; undefined when not computed).
  torch::Tensor huber, kld, div_reg, pose_l1, z_l1, rand_vids, gen_error, dis_error, c_pos, c_neg, phy, total;
  // val-style numbers for logging: the final level's Huber term alone (published `final_loss`).
  double final_huber = 0;
  bool d_step = false;
  // keep_outputs: audio features, contrastive text features, the three cascades and D outputs.
  AudioFeatures audio;
  torch::Tensor text_feat, dis_real, dis_fake_dstep, dis_fake_gstep;
  CascadeOutput dstep, gstep, rand;
  std::map<std::string, torch::Tensor> d_grads;  // capture_d_grads: "dis.<param>" → gradient of the D loss
};

// Runs one iteration in train mode (the caller puts the model in train mode; the discriminator always
// uses batch statistics as published). Error when shapes do not fit the config.
StepResult train_step(HA2GModel& model, Optimizers& opt, const StepInputs& in, const StepOptions& so = {});

// The weighted terms of the published ret dict as (name, value) in the published order.
std::vector<std::string> loss_term_names();

}  // namespace ha2g::train
