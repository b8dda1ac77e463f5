// Convolutional pose encoder / decoder (published PoseEncoderConv, PoseDecoderConv).
#include "model/pose_conv.h"

#include "common/error.h"
#include "model/batch_norm.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

nn::Sequential pose_encoder_net(int64_t pose_dim) {
  return nn::Sequential(Chain(conv1d(pose_dim, 32, 3), BatchNorm1d(32), lrelu(0.2)),
                        Chain(conv1d(32, 64, 3), BatchNorm1d(64), lrelu(0.2)),
                        Chain(conv1d(64, 64, 4, 2), BatchNorm1d(64), lrelu(0.2)), conv1d(64, 32, 3));
}

nn::Sequential pose_encoder_out_net(int64_t out_size, double s) {
  // 34 → 32 → 30 → 14 → 12 frames × 32 channels = 384 (flattened channel-major).
  return nn::Sequential(nn::Linear(384, 256), BatchNorm1d(256), lrelu(s), nn::Linear(256, 128),
                        BatchNorm1d(128), lrelu(s), nn::Linear(128, out_size));
}

nn::Sequential pose_decoder_pre_net(int64_t in_size, double s) {
  return nn::Sequential(nn::Linear(in_size, 64), BatchNorm1d(64), lrelu(s), nn::Linear(64, 136));
}

nn::Sequential pose_decoder_net(int64_t pose_dim) {
  return nn::Sequential(nn::ConvTranspose1d(nn::ConvTranspose1dOptions(4, 32, 3)), BatchNorm1d(32), lrelu(0.2),
                        nn::ConvTranspose1d(nn::ConvTranspose1dOptions(32, 32, 3)), BatchNorm1d(32), lrelu(0.2),
                        conv1d(32, 32, 3), conv1d(32, pose_dim, 3));
}

PoseEncoderConvImpl::PoseEncoderConvImpl(const PoseEncoderConvOptions& o) : options(o) {
  net = register_module("net", pose_encoder_net(o.pose_dim()));
  out_net = register_module("out_net", pose_encoder_out_net(o.out_size(), o.linear_leaky_slope()));
  if (o.heads()) {
    fc_mu = register_module("fc_mu", nn::Linear(o.out_size(), o.out_size()));
    fc_logvar = register_module("fc_logvar", nn::Linear(o.out_size(), o.out_size()));
  }
}

PoseEncoding PoseEncoderConvImpl::forward(const torch::Tensor& poses, const torch::Tensor& eps) {
  check_poses(poses, 34, options.pose_dim(), "pose encoder input");
  auto out = out_net->forward(net->forward(poses.transpose(1, 2)).flatten(1));
  PoseEncoding e;
  if (!options.heads()) {
    e.z = out;
    return e;
  }
  e.mu = fc_mu(out);
  e.logvar = fc_logvar(out);
  e.z = eps.defined() ? e.mu + eps * torch::exp(0.5 * e.logvar) : e.mu;
  return e;
}

PoseDecoderConvImpl::PoseDecoderConvImpl(const PoseDecoderConvOptions& o) : options(o) {
  pre_net = register_module("pre_net", pose_decoder_pre_net(o.in_size(), o.linear_leaky_slope()));
  net = register_module("net", pose_decoder_net(o.pose_dim()));
}

torch::Tensor PoseDecoderConvImpl::forward(const torch::Tensor& latent) {
  require(latent.defined() && latent.dim() == 2 && latent.size(1) == options.in_size(), "pose decoder input",
          "expected (B, " + std::to_string(options.in_size()) + ")");
  auto y = pre_net->forward(latent).view({latent.size(0), 4, -1});
  return net->forward(y).transpose(1, 2);
}

}  // namespace ha2g
