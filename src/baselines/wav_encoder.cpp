// Raw-waveform encoder of the Trimodal / Joint Embedding baselines.
#include "baselines/wav_encoder.h"

#include "common/error.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

WavEncoderImpl::WavEncoderImpl(const WavEncoderOptions& o) : options(o) {
  const double s = o.leaky_slope();
  feat_extractor = register_module(
      "feat_extractor",
      nn::Sequential(nn::Conv1d(nn::Conv1dOptions(1, 16, 15).stride(5).padding(1600)), nn::BatchNorm1d(16), lrelu(s),
                     conv1d(16, 32, 15, 6), nn::BatchNorm1d(32), lrelu(s), conv1d(32, 64, 15, 6), nn::BatchNorm1d(64),
                     lrelu(s), conv1d(64, o.out_size(), 15, 6)));
}

int64_t WavEncoderImpl::frames_for(int64_t samples) {
  auto conv = [](int64_t n, int64_t pad, int64_t stride) { return n + 2 * pad < 15 ? 0 : (n + 2 * pad - 15) / stride + 1; };
  int64_t n = conv(samples, 1600, 5);
  for (int i = 0; i < 3 && n > 0; ++i) n = conv(n, 0, 6);
  return n;
}

torch::Tensor WavEncoderImpl::forward(const torch::Tensor& wav) {
  require(wav.defined() && wav.dim() == 2, "waveform", "expected (B, samples) audio, got " +
                                                          (wav.defined() ? shape_str(wav.sizes().vec()) : std::string("nothing")));
  require(frames_for(wav.size(1)) >= 1, "waveform", "too short for the wave encoder (" + std::to_string(wav.size(1)) + " samples)");
  return feat_extractor->forward(wav.unsqueeze(1)).transpose(1, 2);
}

}  // namespace ha2g
