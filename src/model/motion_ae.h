// Motion autoencoder: the TED-Expressive FGD feature network (DESIGN §6.6, published MotionAE).
#pragma once
#include <torch/torch.h>

namespace ha2g {

struct MotionAEOptions {
  explicit MotionAEOptions(int64_t pose_dim) : pose_dim_(pose_dim) {}
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(int64_t, latent_dim) = 128;
  TORCH_ARG(int64_t, n_frames) = 34;  // only 34 is supported (the published Linear(384, 256))
  // Negative slope of the LeakyReLUs after the Linear layers (encoder out_net, decoder pre_net):
  // published 1.0 (nn.LeakyReLU(True), identity; quirk fgd_leaky_slope1), fixed 0.2.
  TORCH_ARG(double, linear_leaky_slope) = 1.0;
};

struct MotionAEOutput {
  torch::Tensor recon;   // (B, 34, pose_dim)
  torch::Tensor latent;  // (B, latent_dim)
};

struct MotionAEImpl : torch::nn::Module {
  explicit MotionAEImpl(const MotionAEOptions& o);
  torch::Tensor encode(const torch::Tensor& poses);   // (B, 34, pose_dim) → (B, latent) (the FGD feature)
  torch::Tensor decode(const torch::Tensor& latent);  // (B, latent) → (B, 34, pose_dim)
  MotionAEOutput forward(const torch::Tensor& poses);
  MotionAEOptions options;
  // encoder.net.{0,1,2}.{0 conv,1 BN}, encoder.net.3, encoder.out_net.{0,1,3,4,6};
  // decoder.pre_net.{0,1,3}, decoder.net.{0 convT,1 BN,3 convT,4 BN,6 conv,7 conv}
  std::shared_ptr<torch::nn::Module> encoder, decoder;
  torch::nn::Sequential enc_net{nullptr}, enc_out{nullptr}, dec_pre{nullptr}, dec_net{nullptr};
};
TORCH_MODULE(MotionAE);

}  // namespace ha2g
