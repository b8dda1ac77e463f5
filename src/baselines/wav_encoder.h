// WavEncoder of the Trimodal and Joint Embedding baselines (published multimodal_context_net.WavEncoder):
// four strided 1-D convolutions over the raw 16 kHz waveform → one 32-d feature per pose frame.
#pragma once
#include <torch/torch.h>

namespace ha2g {

struct WavEncoderOptions {
  TORCH_ARG(int64_t, out_size) = 32;     // channels of the last conv (the feature size per frame)
  TORCH_ARG(double, leaky_slope) = 0.3;  // LeakyReLU(0.3) after each BN (published)
};

struct WavEncoderImpl : torch::nn::Module {
  explicit WavEncoderImpl(const WavEncoderOptions& o = {});
  // (B, S) float waveform → (B, T, out_size); S = 36267 samples (34/15 s at 16 kHz) gives T = 34.
  torch::Tensor forward(const torch::Tensor& wav);
  // Frames produced for `samples` input samples (the conv arithmetic; 0 when too short).
  static int64_t frames_for(int64_t samples);
  WavEncoderOptions options;
  // feat_extractor.{0 conv, 1 BN, 2 LReLU, 3 conv, 4 BN, 5, 6 conv, 7 BN, 8, 9 conv}
  torch::nn::Sequential feat_extractor{nullptr};
};
TORCH_MODULE(WavEncoder);

}  // namespace ha2g
