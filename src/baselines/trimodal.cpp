// Trimodal baseline generator: WavEncoder features into the shared level generator.
#include "baselines/trimodal.h"

#include "common/error.h"

namespace ha2g {

namespace {
void set_slope(torch::nn::Sequential& seq, size_t index, double slope) {
  auto* l = seq[index]->as<torch::nn::LeakyReLU>();
  require(l != nullptr, "baseline", "expected a LeakyReLU at index " + std::to_string(index));
  l->options.negative_slope(slope);
}
}  // namespace

TrimodalGeneratorImpl::TrimodalGeneratorImpl(const PoseGeneratorOptions& o, double out_leaky_slope) : PoseGeneratorImpl(o) {
  audio_encoder = register_module("audio_encoder", WavEncoder(WavEncoderOptions().out_size(o.feat_size())));
  set_slope(out, 1, out_leaky_slope);
}

Discriminator make_conv_discriminator(const DiscriminatorOptions& o, double leaky_slope) {
  Discriminator d(o);
  set_slope(d->pre_conv, 2, leaky_slope);
  set_slope(d->pre_conv, 5, leaky_slope);
  return d;
}

GeneratorOutput TrimodalGeneratorImpl::forward(const torch::Tensor& pre_seq, const torch::Tensor& text,
                                               const torch::Tensor& wav, const torch::Tensor& vid,
                                               const torch::Tensor& eps, torch::Tensor* audio_feat) {
  torch::Tensor a;
  if (options.input_context() != InputContext::kNone) a = audio_encoder(wav);
  if (audio_feat) *audio_feat = a;
  return PoseGeneratorImpl::forward(pre_seq, text, a, vid, eps);
}

torch::Tensor seed_pre_seq(const torch::Tensor& target, int64_t n_pre_poses) {
  require(target.defined() && target.dim() == 3 && target.size(1) >= n_pre_poses, "seed poses",
          "target must be (B, T >= n_pre_poses, D)");
  auto pre = torch::zeros({target.size(0), target.size(1), target.size(2) + 1}, target.options());
  pre.slice(1, 0, n_pre_poses).slice(2, 0, target.size(2)).copy_(target.slice(1, 0, n_pre_poses));
  pre.slice(1, 0, n_pre_poses).select(2, target.size(2)).fill_(1);
  return pre;
}

}  // namespace ha2g
