// Discriminator (Hierarchical_ConvDiscriminator) and motion autoencoder (MotionAE, the FGD network).
#include "model/discriminator.h"

#include "common/error.h"
#include "model/chain.h"

namespace ha2g {
namespace nn = torch::nn;

namespace {
nn::Conv1d conv1d(int64_t in, int64_t out, int64_t k, int64_t stride = 1) {
  return nn::Conv1d(nn::Conv1dOptions(in, out, k).stride(stride));
}
nn::LeakyReLU lrelu(double slope) { return nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(slope)); }

void check_poses(const torch::Tensor& p, int64_t frames, int64_t dim, const char* what) {
  require(p.defined() && p.dim() == 3 && p.size(1) == frames && p.size(2) == dim, what,
          "expected (B, " + std::to_string(frames) + ", " + std::to_string(dim) + ") poses, got " +
              (p.defined() ? shape_str(p.sizes().vec()) : std::string("nothing")));
}
}  // namespace

DiscriminatorImpl::DiscriminatorImpl(const DiscriminatorOptions& o) : options(o) {
  require(o.n_frames() > 6, "discriminator", "n_frames must be > 6");
  pre_conv = register_module("pre_conv", nn::Sequential(conv1d(o.input_size(), 16, 3), nn::BatchNorm1d(16), lrelu(0.01),
                                                        conv1d(16, 8, 3), nn::BatchNorm1d(8), lrelu(0.01),
                                                        conv1d(8, 8, 3)));
  gru = register_module("gru", nn::GRU(nn::GRUOptions(8, o.hidden_size())
                                           .num_layers(o.n_layers())
                                           .bidirectional(true)
                                           .batch_first(true)
                                           .dropout(o.n_layers() > 1 ? o.gru_dropout() : 0.0)));
  out = register_module("out", nn::Linear(o.hidden_size(), 1));
  out2 = register_module("out2", nn::Linear(o.n_frames() - 6, 1));
}

torch::Tensor DiscriminatorImpl::forward(const torch::Tensor& poses, torch::Tensor* logit, torch::Tensor* pre) {
  check_poses(poses, options.n_frames(), options.input_size(), "discriminator input");
  const int64_t B = poses.size(0);
  auto feat = pre_conv->forward(poses.transpose(1, 2));
  if (pre) *pre = feat;
  auto h = sum_directions(run_gru(gru, feat.transpose(1, 2), gru_backend), options.hidden_size());
  auto y = out(h.reshape({-1, options.hidden_size()})).view({B, -1});
  auto l = out2(y);
  if (logit) *logit = l;
  return torch::sigmoid(l);
}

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
