// Audio encoder (ResNetSE34 + hierarchical heads + style coordinator) and the identity-encoder variant.
#include "model/audio_encoder.h"
#include "model/batch_norm.h"

#include "common/error.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

namespace {

nn::Conv2d conv2d(int64_t in, int64_t out, int64_t k, int64_t stride, int64_t pad, bool bias) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(pad).bias(bias));
}

// Published ResNetSE init: every Conv2d kaiming-normal (fan_out, relu); BN weight 1, bias 0 (defaults).
void kaiming_init_convs(nn::Module& root) {
  torch::NoGradGuard ng;
  for (auto& m : root.modules(/*include_self=*/false)) {  // the root is never a conv
    if (auto* c = m->as<nn::Conv2dImpl>()) nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
  }
}

// (B, C, H, W) → (B, W, C·H) with index c·H + h, then Linear per time step.
torch::Tensor head_fc(const torch::Tensor& x, nn::Linear& fc) {
  const int64_t B = x.size(0), W = x.size(3);
  auto y = x.reshape({B, -1, W}).transpose(1, 2);
  return fc(y);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------

SEBasicBlockImpl::SEBasicBlockImpl(int64_t inplanes, int64_t planes, int64_t stride, bool with_downsample,
                                   int64_t reduction) {
  conv1 = register_module("conv1", conv2d(inplanes, planes, 3, stride, 1, false));
  bn1 = register_module("bn1", nn::BatchNorm2d(planes));
  conv2 = register_module("conv2", conv2d(planes, planes, 3, 1, 1, false));
  bn2 = register_module("bn2", nn::BatchNorm2d(planes));
  se = register_module("se", std::make_shared<nn::Module>("SELayer"));
  se_fc = se->register_module("fc", nn::Sequential(nn::Linear(planes, planes / reduction), nn::ReLU(),
                                                    nn::Linear(planes / reduction, planes), nn::Sigmoid()));
  if (with_downsample)
    downsample = register_module("downsample",
                                 nn::Sequential(conv2d(inplanes, planes, 1, stride, 0, false), BatchNorm2d(planes)));
}

torch::Tensor SEBasicBlockImpl::forward(const torch::Tensor& x) {
  // Published order: conv → ReLU → BN (not BN → ReLU).
  auto out = batch_norm(*bn1, torch::relu(conv1(x)));
  out = batch_norm(*bn2, conv2(out));
  auto w = se_fc->forward(out.mean({2, 3}));
  out = out * w.unsqueeze(2).unsqueeze(3);
  auto res = downsample ? downsample->forward(x) : x;
  return torch::relu(out + res);
}

// ---------------------------------------------------------------------------------------------------------

ResNetSEImpl::ResNetSEImpl(const AudioEncoderOptions& o) : options(o) {
  require(o.layers().size() == 4 && o.num_filters().size() == 4, "audio encoder", "needs 4 stages");
  require(o.num_filters() == std::vector<int64_t>({32, 64, 128, 256}) && o.n_mels() == 128, "audio encoder",
          "the heads are sized for num_filters [32, 64, 128, 256] and 128 mel bands");
  require(o.n_levels() >= 1 && o.n_levels() <= 64, "audio encoder", "n_levels must be in [1, 64]");
  const auto& f = o.num_filters();
  conv1 = register_module("conv1", conv2d(1, f[0], 3, 1, 1, true));
  bn1 = register_module("bn1", nn::BatchNorm2d(f[0]));
  // Heads: sizes of the published code for a 128 × 70 (or 69) input, i.e. 34 output frames.
  conv_low = register_module("conv_low", conv2d(64, 64, 2, 1, 0, true));
  bn_low = register_module("bn_low", nn::BatchNorm2d(64));
  fc_low = register_module("fc_low", nn::Linear(63 * 64, o.out_size()));
  conv_mid = register_module("conv_mid", conv2d(32, 32, 3, 1, 0, true));
  bn_mid = register_module("bn_mid", nn::BatchNorm2d(32));
  fc_mid = register_module("fc_mid", nn::Linear(62 * 32, o.out_size()));
  conv_high = register_module("conv_high", conv2d(16, 16, 3, 1, 0, true));
  bn_high = register_module("bn_high", nn::BatchNorm2d(16));
  fc_high = register_module("fc_high", nn::Linear(62 * 16, o.out_size()));
  int64_t inplanes = f[0];
  auto make_layer = [&](int64_t planes, int64_t blocks, int64_t stride) {
    nn::Sequential seq;
    seq->push_back(SEBasicBlock(inplanes, planes, stride, stride != 1 || inplanes != planes));
    inplanes = planes;
    for (int64_t i = 1; i < blocks; ++i) seq->push_back(SEBasicBlock(inplanes, planes, 1, false));
    return seq;
  };
  layer1 = register_module("layer1", make_layer(f[0], o.layers()[0], 1));
  layer2 = register_module("layer2", make_layer(f[1], o.layers()[1], 2));
  layer3 = register_module("layer3", make_layer(f[2], o.layers()[2], 2));
  layer4 = register_module("layer4", make_layer(f[3], o.layers()[3], 2));
  if (o.speaker_style()) {
    require(o.n_speakers() >= 1, "audio encoder", "n_speakers must be >= 1");
    speaker_embedding = register_module(
        "speaker_embedding", nn::Sequential(nn::Embedding(o.n_speakers(), o.speaker_embed_size()),
                                            nn::Linear(o.speaker_embed_size(), o.speaker_embed_size())));
    fc1 = register_module("fc1", nn::Linear(o.speaker_embed_size(), 32));
    fc2 = register_module("fc2", nn::Linear(32, o.n_levels() * 3));
  }
  kaiming_init_convs(*this);
}

AudioFeatures ResNetSEImpl::heads(const torch::Tensor& x) {
  AudioFeatures f;
  auto y = batch_norm(*bn1, torch::relu(conv1(x)));
  y = layer1->forward(y);
  auto feat1 = layer2->forward(y);
  auto feat2 = layer3->forward(feat1);
  auto feat3 = layer4->forward(feat2);
  f.layer3 = feat2;
  f.layer4 = feat3;
  f.low = head_fc(batch_norm(*bn_low, torch::relu(conv_low(feat1))), fc_low);
  f.mid = head_fc(batch_norm(*bn_mid, torch::relu(conv_mid(torch::pixel_shuffle(feat2, 2)))), fc_mid);
  f.high = head_fc(batch_norm(*bn_high, torch::relu(conv_high(torch::pixel_shuffle(feat3, 4)))), fc_high);
  return f;
}

torch::Tensor ResNetSEImpl::style_weight(const torch::Tensor& vid, torch::Tensor* logits) {
  require(speaker_embedding.ptr() != nullptr, "audio encoder", "built without the speaker style coordinator");
  require(vid.defined() && vid.dim() == 1 && vid.scalar_type() == torch::kInt64, "vid",
          "speaker ids must be a (B,) int64 tensor");
  if (vid.numel() > 0) {
    auto mm = torch::aminmax(vid);
    const int64_t lo = std::get<0>(mm).item<int64_t>(), hi = std::get<1>(mm).item<int64_t>();
    require(lo >= 0 && hi < options.n_speakers(), "vid",
            "speaker id " + std::to_string(lo < 0 ? lo : hi) + " outside [0, " + std::to_string(options.n_speakers()) + ")");
  }
  auto x = torch::elu(speaker_embedding->forward(vid));
  x = torch::elu(fc1(x));
  auto l = fc2(x);
  if (logits) *logits = l;
  return torch::softmax(l.reshape({vid.size(0), 3, options.n_levels()}), 1);
}

// ---------------------------------------------------------------------------------------------------------

namespace {
void check_spec(const torch::Tensor& spec, int64_t n_mels) {
  require(spec.defined() && spec.dim() == 3, "spectrogram",
          "expected (B, " + std::to_string(n_mels) + ", 70), got " +
              (spec.defined() ? shape_str(spec.sizes().vec()) : std::string("nothing")));
  require(spec.size(1) == n_mels, "spectrogram",
          "expected " + std::to_string(n_mels) + " mel bands, got " + shape_str(spec.sizes().vec()));
  require(spec.size(2) == 69 || spec.size(2) == 70, "spectrogram",
          "width must be 69 or 70 frames (a 34-frame window), got " + std::to_string(spec.size(2)));
  require(spec.is_floating_point(), "spectrogram", "must be a floating tensor");
}
}  // namespace

HierarchicalWavEncoderImpl::HierarchicalWavEncoderImpl(const AudioEncoderOptions& o) : options(o) {
  feat_extractor = register_module("feat_extractor", ResNetSE(o));
}

AudioFeatures HierarchicalWavEncoderImpl::forward(const torch::Tensor& spec, const torch::Tensor& vid) {
  check_spec(spec, options.n_mels());
  require(vid.defined() && vid.dim() == 1 && vid.size(0) == spec.size(0), "vid",
          "expected one speaker id per spectrogram (" + std::to_string(spec.size(0)) + ")");
  auto f = feat_extractor->heads(spec.unsqueeze(1));
  f.weight = feat_extractor->style_weight(vid, &f.style_logits);
  f.blend = blend_audio_features(f.weight, f.low, f.mid, f.high);
  return f;
}

AudioFeatures HierarchicalWavEncoderImpl::forward_with_weight(const torch::Tensor& spec, const torch::Tensor& weight) {
  check_spec(spec, options.n_mels());
  require(weight.defined() && weight.dim() == 3 && weight.size(0) == spec.size(0) && weight.size(1) == 3 &&
              weight.size(2) == options.n_levels(),
          "style weight", "expected (B, 3, " + std::to_string(options.n_levels()) + ")");
  auto f = feat_extractor->heads(spec.unsqueeze(1));
  f.weight = weight;
  f.blend = blend_audio_features(f.weight, f.low, f.mid, f.high);
  return f;
}

std::vector<torch::Tensor> blend_audio_features(const torch::Tensor& weight, const torch::Tensor& low,
                                                const torch::Tensor& mid, const torch::Tensor& high) {
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < weight.size(2); ++i) {
    auto w = [&](int64_t k) { return weight.select(1, k).select(1, i).view({-1, 1, 1}); };
    out.push_back(low * w(0) + mid * w(1) + high * w(2));
  }
  return out;
}

std::vector<torch::Tensor> select_audio_levels(const AudioFeatures& f, AudioLevels audio_levels) {
  if (audio_levels == AudioLevels::kAll) return f.blend;
  const torch::Tensor* t = nullptr;
  if (audio_levels == AudioLevels::kHigh) t = &f.high;
  else if (audio_levels == AudioLevels::kMid) t = &f.mid;
  else t = &f.low;
  return std::vector<torch::Tensor>(f.blend.size(), *t);
}

// ---------------------------------------------------------------------------------------------------------
// Identity encoder (ResNet-18 backbone; torchvision's block layout, ReLU after BN).

namespace {
struct BasicBlockImpl : nn::Module {
  BasicBlockImpl(int64_t in, int64_t planes, int64_t stride) {
    conv1 = register_module("conv1", conv2d(in, planes, 3, stride, 1, false));
    bn1 = register_module("bn1", nn::BatchNorm2d(planes));
    conv2 = register_module("conv2", conv2d(planes, planes, 3, 1, 1, false));
    bn2 = register_module("bn2", nn::BatchNorm2d(planes));
    if (stride != 1 || in != planes)
      downsample = register_module("downsample", nn::Sequential(conv2d(in, planes, 1, stride, 0, false), BatchNorm2d(planes)));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    auto out = torch::relu(batch_norm(*bn1, conv1(x)));
    out = batch_norm(*bn2, conv2(out));
    return torch::relu(out + (downsample ? downsample->forward(x) : x));
  }
  nn::Conv2d conv1{nullptr}, conv2{nullptr};
  nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
  nn::Sequential downsample{nullptr};
};
TORCH_MODULE(BasicBlock);

int64_t conv_out(int64_t s, int64_t k, int64_t stride, int64_t pad) { return (s + 2 * pad - k) / stride + 1; }
}  // namespace

IdentityEncoderImpl::IdentityEncoderImpl(const IdentityEncoderOptions& o) : options(o) {
  require(o.image_size() >= 32 && o.image_size() <= 512, "identity encoder", "image_size must be in [32, 512]");
  backbone = register_module("backbone", nn::Sequential());
  backbone->push_back(conv2d(3, 64, 7, 2, 3, false));
  backbone->push_back(BatchNorm2d(64));
  backbone->push_back(nn::ReLU());
  backbone->push_back(nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)));
  int64_t in = 64, s = conv_out(conv_out(o.image_size(), 7, 2, 3), 3, 2, 1);
  const int64_t planes[4] = {64, 128, 256, 512};
  for (int i = 0; i < 4; ++i) {
    const int64_t stride = i == 0 ? 1 : 2;
    Chain layer;
    layer->push_back(BasicBlock(in, planes[i], stride));
    layer->push_back(BasicBlock(planes[i], planes[i], 1));
    backbone->push_back(layer);
    in = planes[i];
    s = conv_out(s, 3, stride, 1);
  }
  // No global average pooling (seed): the whole feature map is projected to f_id ∈ R^{3L}.
  proj = register_module("proj", nn::Linear(512 * s * s, 3 * o.n_levels()));
  fc = register_module("fc", nn::Linear(3 * o.n_levels(), 3 * o.n_levels()));
  kaiming_init_convs(*this);
}

torch::Tensor IdentityEncoderImpl::embed(const torch::Tensor& frames) {
  const int64_t S = options.image_size();
  require(frames.dim() == 5 && frames.size(2) == 3 && frames.size(3) == S && frames.size(4) == S && frames.size(1) >= 1,
          "reference frames", "expected (B, M, 3, " + std::to_string(S) + ", " + std::to_string(S) + "), got " +
                                  shape_str(frames.sizes().vec()));
  auto fr = frames.slice(1, 0, std::min<int64_t>(frames.size(1), options.n_ref_frames()));
  const int64_t B = fr.size(0), M = fr.size(1);
  auto y = backbone->forward(fr.reshape({B * M, 3, S, S}).to(torch::kFloat32)).flatten(1);
  return proj(y).view({B, M, -1}).mean(1);
}

torch::Tensor IdentityEncoderImpl::forward(const torch::Tensor& frames, int64_t batch) {
  torch::Tensor fid;
  if (frames.defined() && frames.numel() > 0) {
    fid = embed(frames);
  } else {
    fid = torch::randn({batch, 3 * options.n_levels()}, fc->weight.options());
  }
  return torch::softmax(fc(fid).view({fid.size(0), 3, options.n_levels()}), 1);
}

}  // namespace ha2g
