// Discriminator (published Hierarchical_ConvDiscriminator).
#include "model/discriminator.h"
#include "model/batch_norm.h"

#include "common/error.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

DiscriminatorImpl::DiscriminatorImpl(const DiscriminatorOptions& o) : options(o) {
  require(o.n_frames() > 6, "discriminator", "n_frames must be > 6");
  pre_conv = register_module("pre_conv", nn::Sequential(conv1d(o.input_size(), 16, 3), BatchNorm1d(16), lrelu(0.01),
                                                        conv1d(16, 8, 3), BatchNorm1d(8), lrelu(0.01),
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

}  // namespace ha2g
