// The FGD feature network of either dataset (see feature_net.h).
#include "baselines/feature_net.h"

#include "common/error.h"

namespace ha2g {

FeatureNet::FeatureNet(MotionAE ae) : ae_(std::move(ae)) { require(bool(ae_), "feature network", "no MotionAE"); }

FeatureNet::FeatureNet(EmbeddingNet net) : embed_(std::move(net)) {
  require(bool(embed_), "feature network", "no EmbeddingNet");
  require(embed_->pose_only(), "feature network", "an EmbeddingNet is an FGD network only in pose mode");
}

FgdNet FeatureNet::kind() const {
  require(bool(*this), "feature network", "empty");
  return ae_ ? FgdNet::kMotionAE : FgdNet::kEmbeddingNet;
}

int64_t FeatureNet::pose_dim() const {
  return kind() == FgdNet::kMotionAE ? ae_->options.pose_dim() : embed_->options.pose_dim();
}

int64_t FeatureNet::feature_dim() const {
  return kind() == FgdNet::kMotionAE ? ae_->options.latent_dim() : embed_->pose_encoder->fc_mu->options.out_features();
}

torch::Tensor FeatureNet::encode(const torch::Tensor& poses) const {
  if (kind() == FgdNet::kMotionAE) return ae_.ptr()->encode(poses);
  return embed_.ptr()->pose_encoder->forward(poses).mu;  // published poses_feat = mu (no sampling)
}

torch::Tensor FeatureNet::reconstruct(const torch::Tensor& poses) const {
  if (kind() == FgdNet::kMotionAE) return ae_.ptr()->forward(poses).recon;
  EmbeddingInputs in;
  in.poses = poses;
  return embed_.ptr()->forward(in, EmbedMode::Pose).out_poses;
}

torch::nn::Module& FeatureNet::module() const {
  if (kind() == FgdNet::kMotionAE) return *ae_.ptr();
  return *embed_.ptr();
}

}  // namespace ha2g
