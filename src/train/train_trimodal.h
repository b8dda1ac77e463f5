// One training iteration of the Trimodal baseline (published train_eval/train_gan.py: train_iter_gan):
// after the warm-up a discriminator step, then the generator step with the Huber reconstruction, the
// speaker KLD, the diversity regularisation against shuffled speakers and (after the warm-up) the GAN term.
#pragma once
#include <torch/torch.h>

#include <map>
#include <string>

#include "baselines/trimodal.h"
#include "model/config.h"

namespace ha2g::train {

struct TrimodalStepInputs {
  torch::Tensor text, wav, target, vid;  // (B,34) int64, (B,S), (B,34,D), (B,) int64
  torch::Tensor eps_dstep, eps_gstep, eps_rand;  // (B,z) or undefined (drawn)
  torch::Tensor randperm;                        // (B,) or undefined (drawn)
};

struct TrimodalStepResult {
  std::map<std::string, double> ret;  // loss, KLD / DIV_REG when non-zero, gen / dis after the warm-up
  torch::Tensor huber, gen_error, dis_error, kld, div_reg, pose_l1, z_l1, rand_vids, total;  // detached
  GeneratorOutput dstep, gstep, rand;  // detached
  torch::Tensor dis_real, dis_fake, dis_output;
  std::map<std::string, torch::Tensor> d_grads;  // capture_d_grads: D-step gradients
  bool d_step = false;
};

// epoch: the D step and the GAN term run iff epoch > cfg.loss_warmup (and loss_gan_weight > 0).
TrimodalStepResult train_step_trimodal(TrimodalGenerator& gen, Discriminator& dis, torch::optim::Adam& gen_opt,
                                       torch::optim::Adam& dis_opt, const TrimodalStepInputs& in,
                                       const ModelConfig& cfg, int64_t epoch, bool capture_d_grads = false);

}  // namespace ha2g::train
