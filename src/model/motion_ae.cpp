// Motion autoencoder (published MotionAE, the TED-Expressive FGD network): the PoseEncoderConv stack
// without the mu/logvar heads (latent = out_net) and the PoseDecoderConv stack (model/pose_conv.h).
#include "model/motion_ae.h"

#include "common/error.h"
#include "model/layers.h"
#include "model/pose_conv.h"

namespace ha2g {
namespace nn = torch::nn;

MotionAEImpl::MotionAEImpl(const MotionAEOptions& o) : options(o) {
  require(o.n_frames() == 34, "motion autoencoder", "only 34-frame windows are supported");
  const double s = o.linear_leaky_slope();
  encoder = register_module("encoder", std::make_shared<nn::Module>("PoseEncoderConv"));
  enc_net = encoder->register_module("net", pose_encoder_net(o.pose_dim()));
  enc_out = encoder->register_module("out_net", pose_encoder_out_net(o.latent_dim(), s));
  decoder = register_module("decoder", std::make_shared<nn::Module>("PoseDecoderConv"));
  dec_pre = decoder->register_module("pre_net", pose_decoder_pre_net(o.latent_dim(), s));
  dec_net = decoder->register_module("net", pose_decoder_net(o.pose_dim()));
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
