// Motion autoencoder (published MotionAE, the TED-Expressive FGD network).
#include "model/motion_ae.h"

#include "common/error.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

MotionAEImpl::MotionAEImpl(const MotionAEOptions& o) : options(o) {
  require(o.n_frames() == 34, "motion autoencoder", "only 34-frame windows are supported");
  const double s = o.linear_leaky_slope();
  encoder = register_module("encoder", std::make_shared<nn::Module>("PoseEncoderConv"));
  enc_net = encoder->register_module(
      "net", nn::Sequential(Chain(conv1d(o.pose_dim(), 32, 3), nn::BatchNorm1d(32), lrelu(0.2)),
                            Chain(conv1d(32, 64, 3), nn::BatchNorm1d(64), lrelu(0.2)),
                            Chain(conv1d(64, 64, 4, 2), nn::BatchNorm1d(64), lrelu(0.2)), conv1d(64, 32, 3)));
  // 34 → 32 → 30 → 14 → 12 frames × 32 channels = 384 (flattened channel-major).
  enc_out = encoder->register_module(
      "out_net", nn::Sequential(nn::Linear(384, 256), nn::BatchNorm1d(256), lrelu(s), nn::Linear(256, 128),
                                nn::BatchNorm1d(128), lrelu(s), nn::Linear(128, o.latent_dim())));
  decoder = register_module("decoder", std::make_shared<nn::Module>("PoseDecoderConv"));
  dec_pre = decoder->register_module(
      "pre_net", nn::Sequential(nn::Linear(o.latent_dim(), 64), nn::BatchNorm1d(64), lrelu(s), nn::Linear(64, 136)));
  dec_net = decoder->register_module(
      "net", nn::Sequential(nn::ConvTranspose1d(nn::ConvTranspose1dOptions(4, 32, 3)), nn::BatchNorm1d(32), lrelu(0.2),
                            nn::ConvTranspose1d(nn::ConvTranspose1dOptions(32, 32, 3)), nn::BatchNorm1d(32), lrelu(0.2),
                            conv1d(32, 32, 3), conv1d(32, o.pose_dim(), 3)));
}

torch::Tensor MotionAEImpl::encode(const torch::Tensor& poses) {
  check_poses(poses, 34, options.pose_dim(), "motion autoencoder input");
  return enc_out->forward(enc_net->forward(poses.transpose(1, 2)).flatten(1));
}

torch::Tensor MotionAEImpl::decode(const torch::Tensor& latent) {
  require(latent.dim() == 2 && latent.size(1) == options.latent_dim(), "motion autoencoder latent",
          "expected (B, " + std::to_string(options.latent_dim()) + ")");
  auto y = dec_pre->forward(latent).view({latent.size(0), 4, -1});
  return dec_net->forward(y).transpose(1, 2);
}

MotionAEOutput MotionAEImpl::forward(const torch::Tensor& poses) {
  MotionAEOutput r;
  r.latent = encode(poses);
  r.recon = decode(r.latent);
  return r;
}

}  // namespace ha2g
