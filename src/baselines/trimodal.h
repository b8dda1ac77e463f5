// Trimodal baseline (Yoon et al. 2020; published model/multimodal_context_net.py PoseGenerator +
// ConvDiscriminator): raw-waveform encoder + text TCN + speaker VAE → bidirectional GRU. The generator is
// the HA2G level generator (model/generator.h, same published layout) with the WavEncoder in front; the
// discriminator is model/discriminator.h with the published ConvDiscriminator's LeakyReLU(True).
#pragma once
#include <torch/torch.h>

#include "baselines/wav_encoder.h"
#include "model/discriminator.h"
#include "model/generator.h"

namespace ha2g {

struct TrimodalGeneratorImpl : PoseGeneratorImpl {
  // out_leaky_slope: the LeakyReLU of `out` (published nn.LeakyReLU(True) = 1.0; HA2G's level has 0.01).
  TrimodalGeneratorImpl(const PoseGeneratorOptions& o, double out_leaky_slope);
  // pre_seq (B, 34, pose_dim + 1); text (B, 34) int64; wav (B, S) 16 kHz; vid (B,) int64; eps (B, z) or undefined.
  GeneratorOutput forward(const torch::Tensor& pre_seq, const torch::Tensor& text, const torch::Tensor& wav,
                          const torch::Tensor& vid, const torch::Tensor& eps = {}, torch::Tensor* audio_feat = nullptr);
  WavEncoder audio_encoder{nullptr};
};
TORCH_MODULE(TrimodalGenerator);

// The published ConvDiscriminator: Hierarchical_ConvDiscriminator's layout with nn.LeakyReLU(True) (slope
// `leaky_slope`, published 1.0) in pre_conv.
Discriminator make_conv_discriminator(const DiscriminatorOptions& o, double leaky_slope);

// The published pre_seq: zeros (B, T, pose_dim + 1), frames < n_pre: the target and the constraint bit 1.
torch::Tensor seed_pre_seq(const torch::Tensor& target, int64_t n_pre_poses);

}  // namespace ha2g
