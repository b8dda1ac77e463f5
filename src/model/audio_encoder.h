// Audio encoder E_a (DESIGN §6.1): ResNetSE34 with SE blocks (ReLU before BN, as published), three heads
// (low / mid via PixelShuffle 2 / high via PixelShuffle 4) and the style coordinator that blends them per
// level. Plus the paper's identity-encoder variant (ResNet-18 over reference frames → 3×L softmax).
// Parameter names are the published ones (feat_extractor.layer1.0.conv1.weight ...).
#pragma once
#include <torch/torch.h>

#include "model/config.h"

#include <string>
#include <vector>

namespace ha2g {

struct SEBasicBlockImpl : torch::nn::Module {
  SEBasicBlockImpl(int64_t inplanes, int64_t planes, int64_t stride, bool with_downsample, int64_t reduction = 8);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
  std::shared_ptr<torch::nn::Module> se;  // "se" with "fc" = Sequential(Linear, ReLU, Linear, Sigmoid)
  torch::nn::Sequential se_fc{nullptr};
  torch::nn::Sequential downsample{nullptr};  // Conv1×1 (no bias), BN — or null
};
TORCH_MODULE(SEBasicBlock);

struct AudioEncoderOptions {
  AudioEncoderOptions(int64_t n_speakers, int64_t n_levels) : n_speakers_(n_speakers), n_levels_(n_levels) {}
  TORCH_ARG(int64_t, n_speakers);   // speaker vocabulary size (style coordinator embedding)
  TORCH_ARG(int64_t, n_levels);     // pose_level: blended features produced (6 or 3; 1 holistic)
  TORCH_ARG(int64_t, out_size) = 32;        // nOut
  TORCH_ARG(int64_t, n_mels) = 128;
  TORCH_ARG(int64_t, speaker_embed_size) = 16;
  TORCH_ARG(bool, speaker_style) = true;    // false (identity: frames): no speaker_embedding/fc1/fc2
  TORCH_ARG(std::vector<int64_t>, layers) = std::vector<int64_t>({3, 4, 6, 3});
  TORCH_ARG(std::vector<int64_t>, num_filters) = std::vector<int64_t>({32, 64, 128, 256});
};

struct AudioFeatures {
  torch::Tensor weight;              // (B, 3, L) style weights (softmax over dim 1)
  torch::Tensor low, mid, high;      // (B, 34, 32)
  std::vector<torch::Tensor> blend;  // L × (B, 34, 32)
  torch::Tensor style_logits;        // (B, 3L) before the softmax (debug)
  torch::Tensor layer3, layer4;      // backbone outputs (debug)
};

// The published ResNetSE ("feat_extractor").
struct ResNetSEImpl : torch::nn::Module {
  explicit ResNetSEImpl(const AudioEncoderOptions& o);
  // x (B, 1, n_mels, T), T ∈ {69, 70}: fills low/mid/high (+ layer3/layer4).
  AudioFeatures heads(const torch::Tensor& x);
  // Style weights (B,3,L) from speaker ids (also fills style_logits when `logits` is given).
  torch::Tensor style_weight(const torch::Tensor& vid, torch::Tensor* logits = nullptr);
  AudioEncoderOptions options;
  torch::nn::Conv2d conv1{nullptr}, conv_low{nullptr}, conv_mid{nullptr}, conv_high{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn_low{nullptr}, bn_mid{nullptr}, bn_high{nullptr};
  torch::nn::Linear fc_low{nullptr}, fc_mid{nullptr}, fc_high{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr}, layer4{nullptr};
  torch::nn::Sequential speaker_embedding{nullptr};  // Embedding(n_spk,16), Linear(16,16)
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(ResNetSE);

// Hierarchical_WavEncoder: input (B, n_mels, T) log-mel dB, T ∈ {69, 70} (Error otherwise).
struct HierarchicalWavEncoderImpl : torch::nn::Module {
  explicit HierarchicalWavEncoderImpl(const AudioEncoderOptions& o);
  // Published forward: speaker-id style coordinator.
  AudioFeatures forward(const torch::Tensor& spec, const torch::Tensor& vid);
  // With style weights given (B,3,L) (identity encoder variant); no speaker embedding used.
  AudioFeatures forward_with_weight(const torch::Tensor& spec, const torch::Tensor& weight);
  AudioEncoderOptions options;
  ResNetSE feat_extractor{nullptr};
};
TORCH_MODULE(HierarchicalWavEncoder);

// blend_i = w[:,0,i]·low + w[:,1,i]·mid + w[:,2,i]·high for i < L.
std::vector<torch::Tensor> blend_audio_features(const torch::Tensor& weight, const torch::Tensor& low,
                                                const torch::Tensor& mid, const torch::Tensor& high);
// Ablation selector (config audio_levels): "all" = the blends; "high" / "mid" / "low" = that feature for
// every level. Error for another name.
std::vector<torch::Tensor> select_audio_levels(const AudioFeatures& f, AudioLevels audio_levels);

// The paper's speaker identity encoder (seed §2): ResNet-18 backbone (no ImageNet weights, no GAP, no
// classifier) over the first M reference RGB frames (B, M, 3, S, S) in [0,1]; its flattened map is
// projected to R^18 per frame and averaged over frames; then FC(18, 18) → reshape (3, L) → softmax over
// the 3 feature levels. Without frames, f_id ~ N(0, I). Names: backbone.*, proj.*, fc.*.
struct IdentityEncoderOptions {
  IdentityEncoderOptions(int64_t n_levels) : n_levels_(n_levels) {}
  TORCH_ARG(int64_t, n_levels);
  TORCH_ARG(int64_t, image_size) = 112;
  TORCH_ARG(int64_t, n_ref_frames) = 4;
};
struct IdentityEncoderImpl : torch::nn::Module {
  explicit IdentityEncoderImpl(const IdentityEncoderOptions& o);
  torch::Tensor embed(const torch::Tensor& frames);  // (B, M, 3, S, S) → f_id (B, 3L)
  // Style weights (B, 3, L); frames undefined → f_id ~ N(0, I) with batch size `batch`.
  torch::Tensor forward(const torch::Tensor& frames, int64_t batch);
  IdentityEncoderOptions options;
  torch::nn::Sequential backbone{nullptr};
  torch::nn::Linear proj{nullptr}, fc{nullptr};
};
TORCH_MODULE(IdentityEncoder);

}  // namespace ha2g
