// One training iteration of the Speech2Gesture baseline (published train_eval/train_speech2gesture.py):
// one generator forward, the discriminator step (LSGAN on pose differences), then the generator step
// (L1 + GAN) against the updated discriminator.
#pragma once
#include <torch/torch.h>

#include <map>
#include <string>

#include "baselines/speech2gesture.h"

namespace ha2g::train {

struct Speech2GestureStepOptions {
  double regression_weight = 100.0;  // loss_regression_weight
  double gan_weight = 10.0;          // loss_gan_weight
  // Published quirk: the iteration hands pose differences to a discriminator that differences again
  // (D sees second differences); false = D gets the poses (first differences).
  bool dis_double_diff = true;
  bool capture_d_grads = false;  // keep the D-step gradients (they are accumulated on by the G step)
};

struct Speech2GestureStepResult {
  std::map<std::string, double> ret;  // loss = w·l1, gen = w·gen_error, dis = dis_error
  torch::Tensor l1, dis_error, gen_error, total;          // detached
  torch::Tensor out_poses, dis_real, dis_fake, dis_output;  // detached
  std::map<std::string, torch::Tensor> d_grads;           // "param" → D-step gradient
};

Speech2GestureStepResult train_step_speech2gesture(Speech2GestureGenerator& gen, Speech2GestureDiscriminator& dis,
                                                   torch::optim::Adam& gen_opt, torch::optim::Adam& dis_opt,
                                                   const torch::Tensor& spec, const torch::Tensor& target,
                                                   const Speech2GestureStepOptions& so = {});

}  // namespace ha2g::train
