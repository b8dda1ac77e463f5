// The FGD feature network of either dataset behind one interface (DESIGN §6.6): TED-Expressive's MotionAE
// (feature = its latent) and TED Gesture's EmbeddingNet in pose mode (feature = the pose encoder's fc_mu, as
// the published EmbeddingSpaceEvaluator keeps poses_feat with variational_encoding=False).
#pragma once
#include <torch/torch.h>

#include "baselines/embedding_net.h"
#include "model/config.h"
#include "model/motion_ae.h"

namespace ha2g {

class FeatureNet {
 public:
  FeatureNet() = default;  // empty (no network): explicit operator bool is false
  FeatureNet(MotionAE ae);  // NOLINT(google-explicit-constructor): a MotionAE is a feature network
  // Must be in pose mode (the joint-embedding baseline's GRU decoder is not an FGD network): Error otherwise.
  FeatureNet(EmbeddingNet net);  // NOLINT(google-explicit-constructor)
  explicit operator bool() const { return bool(ae_) || bool(embed_); }

  FgdNet kind() const;           // kMotionAE | kEmbeddingNet
  int64_t pose_dim() const;
  int64_t feature_dim() const;   // MotionAE: latent_dim; EmbeddingNet: 32 (fc_mu)
  // (B, 34, pose_dim) → (B, feature_dim): the feature the Fréchet distance is computed on. Gradients flow
  // (the caller sets no-grad); the module's train/eval mode is the caller's.
  torch::Tensor encode(const torch::Tensor& poses) const;
  // (B, 34, pose_dim) → the network's reconstruction (B, 34, pose_dim) (what train-ae trains).
  torch::Tensor reconstruct(const torch::Tensor& poses) const;
  torch::nn::Module& module() const;
  const MotionAE& motion_ae() const { return ae_; }          // null unless kind() == kMotionAE
  const EmbeddingNet& embedding_net() const { return embed_; }  // null unless kind() == kEmbeddingNet

 private:
  MotionAE ae_{nullptr};
  EmbeddingNet embed_{nullptr};
};

}  // namespace ha2g
