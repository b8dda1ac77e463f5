// PoseEncoderConv / PoseDecoderConv (published model/embedding_net.py): the convolutional pose encoder and
// decoder shared by the FGD feature networks (MotionAE for TED-Expressive, EmbeddingNet in pose mode for
// TED Gesture) and the Joint Embedding baseline's pose encoder. 34-frame windows only (Linear(384, 256)).
#pragma once
#include <torch/torch.h>

namespace ha2g {

// The four published Sequentials (also used by MotionAE, whose members they are):
// encoder net (conv stack, (B, pose_dim, 34) → (B, 32, 12)), encoder out_net (384 → 256 → 128 → out),
// decoder pre_net (in → 64 → 136), decoder net ((B, 4, 34) → (B, pose_dim, 34)).
torch::nn::Sequential pose_encoder_net(int64_t pose_dim);
torch::nn::Sequential pose_encoder_out_net(int64_t out_size, double linear_leaky_slope);
torch::nn::Sequential pose_decoder_pre_net(int64_t in_size, double linear_leaky_slope);
torch::nn::Sequential pose_decoder_net(int64_t pose_dim);

struct PoseEncoderConvOptions {
  explicit PoseEncoderConvOptions(int64_t pose_dim) : pose_dim_(pose_dim) {}
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(int64_t, out_size) = 32;  // out_net's last Linear (MotionAE: latent_dim)
  TORCH_ARG(bool, heads) = true;      // fc_mu / fc_logvar (EmbeddingNet: yes; MotionAE: no)
  // Negative slope of the LeakyReLUs after the Linear layers: published 1.0 (nn.LeakyReLU(True) = identity).
  TORCH_ARG(double, linear_leaky_slope) = 1.0;
};

struct PoseEncoding {
  torch::Tensor z, mu, logvar;  // heads: mu/logvar = fc_mu/fc_logvar, z = mu (no sampling); else z = out_net
};

struct PoseEncoderConvImpl : torch::nn::Module {
  explicit PoseEncoderConvImpl(const PoseEncoderConvOptions& o);
  // (B, 34, pose_dim) → encoding. `eps` given (heads only): z = mu + eps·exp(0.5·logvar) (variational).
  PoseEncoding forward(const torch::Tensor& poses, const torch::Tensor& eps = {});
  PoseEncoderConvOptions options;
  torch::nn::Sequential net{nullptr}, out_net{nullptr};
  torch::nn::Linear fc_mu{nullptr}, fc_logvar{nullptr};
};
TORCH_MODULE(PoseEncoderConv);

struct PoseDecoderConvOptions {
  explicit PoseDecoderConvOptions(int64_t pose_dim) : pose_dim_(pose_dim) {}
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(int64_t, in_size) = 32;  // latent size
  TORCH_ARG(double, linear_leaky_slope) = 1.0;
};

struct PoseDecoderConvImpl : torch::nn::Module {
  explicit PoseDecoderConvImpl(const PoseDecoderConvOptions& o);
  torch::Tensor forward(const torch::Tensor& latent);  // (B, in_size) → (B, 34, pose_dim)
  PoseDecoderConvOptions options;
  torch::nn::Sequential pre_net{nullptr}, net{nullptr};
};
TORCH_MODULE(PoseDecoderConv);

}  // namespace ha2g
