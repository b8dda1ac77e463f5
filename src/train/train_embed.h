// One training iteration of the EmbeddingNet family (published train_eval/train_joint_embed.py:
// train_iter_embed, and scripts/train_feature_extractor.py: train_iter): the Joint Embedding baseline
// (mode random: the decoder is fed the context or the pose feature by a coin flip) and the TED Gesture FGD
// network (pose mode). Loss = Σ over the batch of per-sample mean |recon − target| (+ the same on frame
// differences when pose_diff).
#pragma once
#include <torch/torch.h>

#include <map>
#include <optional>
#include <string>

#include "baselines/embedding_net.h"

namespace ha2g::train {

struct EmbedStepOptions {
  // train_iter_embed disables the pose-difference term (`if False`); train_feature_extractor.train_iter (how
  // the published TED Gesture FGD checkpoint was trained) enables it (`if True`).
  bool pose_diff = false;
  std::optional<EmbedMode> mode;  // published: the net's own mode (train_iter_embed's mode argument)
};

// Per-sample mean L1 (+ mean L1 of frame differences), summed over the batch (the published recon_loss).
torch::Tensor embed_recon_loss(const torch::Tensor& recon, const torch::Tensor& target, bool pose_diff);

struct EmbedStepResult {
  std::map<std::string, double> ret;  // {"loss"}
  torch::Tensor recon_loss;           // detached
  EmbeddingOutput out;                // detached outputs of the train-mode forward
};

// in.poses = the target windows; in.pre_poses defaults to their first n_pre_poses frames.
EmbedStepResult train_step_embed(EmbeddingNet& net, torch::optim::Adam& opt, EmbeddingInputs in,
                                 const EmbedStepOptions& so = {});

}  // namespace ha2g::train

#include "model/motion_ae.h"
#include "train/losses.h"

namespace ha2g::train {

// One iteration of the TED-Expressive FGD network (published train_feature_extractor_expressive.py loop
// body): zero_grad, MotionAE forward, autoencoder_loss (L1 + frame-difference L1 + cos_weight·Σ(1 − cos)),
// backward, step.
struct MotionAEStepResult {
  AutoencoderTerms terms;      // detached
  torch::Tensor recon, latent;  // detached
};
MotionAEStepResult train_step_motion_ae(MotionAE& ae, torch::optim::Adam& opt, const torch::Tensor& target,
                                        double cos_weight);

}  // namespace ha2g::train
