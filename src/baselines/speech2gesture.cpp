// Speech2Gesture baseline: TF-padded convs, spectrogram encoder + U-Net generator, discriminator.
#include "baselines/speech2gesture.h"

#include <cmath>

#include "common/error.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

TfConvImpl::TfConvImpl(const TfConvOptions& o) : options(o) {
  require(o.dims() == 1 || o.dims() == 2, "tf conv", "dims must be 1 or 2");
  std::vector<int64_t> shape{o.out_channels(), o.in_channels(), o.kernel_size()};
  if (o.dims() == 2) shape.push_back(o.kernel_size());
  // nn.Conv*d's reset_parameters: kaiming_uniform(a=√5) = U(±1/√fan_in) for weight and bias.
  int64_t fan_in = o.in_channels() * o.kernel_size() * (o.dims() == 2 ? o.kernel_size() : 1);
  const double bound = 1.0 / std::sqrt(double(fan_in));
  weight = register_parameter("weight", torch::empty(shape).uniform_(-bound, bound));
  bias = register_parameter("bias", torch::empty({o.out_channels()}).uniform_(-bound, bound));
}

torch::Tensor TfConvImpl::forward(const torch::Tensor& x0) {
  const auto& o = options;
  const int64_t s = o.stride(), k = o.kernel_size();
  if (!o.same()) {
    return o.dims() == 1 ? torch::conv1d(x0, weight, bias, s) : torch::conv2d(x0, weight, bias, s);
  }
  std::vector<int64_t> pad, extra;  // per spatial dim
  for (int64_t d = 0; d < o.dims(); ++d) {
    const int64_t in = x0.size(2 + d);
    const int64_t out_size = (in + s - 1) / s;
    const int64_t total = std::max<int64_t>(0, (out_size - 1) * s + k - in);
    pad.push_back(total / 2);
    extra.push_back(total % 2);
  }
  torch::Tensor x = x0;
  if (o.dims() == 1) {
    if (extra[0]) x = torch::constant_pad_nd(x, {0, extra[0]});
    return torch::conv1d(x, weight, bias, s, pad[0]);
  }
  if (extra[0] || extra[1]) x = torch::constant_pad_nd(x, {0, extra[1], 0, extra[0]});
  return torch::conv2d(x, weight, bias, s, {pad[0], pad[1]});
}

namespace {

// Published ConvNormRelu: TF conv → BatchNorm → LeakyReLU(0.2); k3 s1, or k4 s2 when downsampling.
Chain conv_norm_relu(int64_t dims, int64_t in, int64_t out, bool downsample, bool same = true, int64_t k = 0,
                     int64_t s = 0) {
  if (k == 0) {
    k = downsample ? 4 : 3;
    s = downsample ? 2 : 1;
  }
  TfConv conv(TfConvOptions(dims, in, out, k).stride(s).same(same));
  if (dims == 1) return Chain(conv, nn::BatchNorm1d(out), lrelu(0.2));
  return Chain(conv, nn::BatchNorm2d(out), lrelu(0.2));
}

}  // namespace

UnetUpImpl::UnetUpImpl(int64_t in, int64_t out) { conv = register_module("conv", conv_norm_relu(1, in, out, false)); }

torch::Tensor UnetUpImpl::forward(const torch::Tensor& x, const torch::Tensor& skip) {
  auto up = torch::repeat_interleave(x, 2, 2).slice(2, 0, skip.size(2));
  return conv->forward(up + skip);
}

Speech2GestureGeneratorImpl::Speech2GestureGeneratorImpl(const Speech2GestureOptions& o) : options(o) {
  require(o.width1() >= 1 && o.width2() >= 1 && o.width3() >= 1, "speech2gesture", "channel widths must be >= 1");
  require(o.n_frames() >= 2 && o.n_pre_poses() >= 1 && o.n_pre_poses() <= o.n_frames(), "speech2gesture",
          "needs n_frames >= 2 and 1 <= n_pre_poses <= n_frames");
  const int64_t a = o.width1(), b = o.width2(), c = o.width3();
  audio_encoder = register_module("audio_encoder", std::make_shared<nn::Module>("AudioEncoder"));
  first_net = audio_encoder->register_module(
      "first_net", nn::Sequential(conv_norm_relu(2, 1, a, false), conv_norm_relu(2, a, a, true),
                                  conv_norm_relu(2, a, b, false), conv_norm_relu(2, b, b, true),
                                  conv_norm_relu(2, b, c, false), conv_norm_relu(2, c, c, true),
                                  conv_norm_relu(2, c, c, false), conv_norm_relu(2, c, c, false, /*same=*/false)));
  down1 = audio_encoder->register_module("down1", nn::Sequential(conv_norm_relu(1, c, c, false), conv_norm_relu(1, c, c, false)));
  for (int i = 2; i <= 6; ++i)
    down.push_back(audio_encoder->register_module("down" + std::to_string(i), conv_norm_relu(1, c, c, true)));
  for (int i = 1; i <= 5; ++i) up.push_back(audio_encoder->register_module("up" + std::to_string(i), UnetUp(c, c)));
  pre_pose_encoder = register_module(
      "pre_pose_encoder", nn::Sequential(nn::Linear(o.n_pre_poses() * o.pose_dim(), o.pre_pose_hidden()),
                                         nn::BatchNorm1d(o.pre_pose_hidden()), nn::ReLU(),
                                         nn::Linear(o.pre_pose_hidden(), o.pre_pose_feat())));
  decoder = register_module("decoder", nn::Sequential(conv_norm_relu(1, c + o.pre_pose_feat(), c, false), conv_norm_relu(1, c, c, false),
                                                      conv_norm_relu(1, c, c, false), conv_norm_relu(1, c, c, false)));
  final_out = register_module("final_out", nn::Conv1d(nn::Conv1dOptions(c, o.pose_dim(), 1)));
}

Speech2GestureOutput Speech2GestureGeneratorImpl::forward(const torch::Tensor& spec, const torch::Tensor& pre_poses) {
  const auto& o = options;
  require(spec.defined() && spec.dim() == 3 && spec.size(1) >= 24 && spec.size(2) >= 24, "speech2gesture spectrogram",
          "expected (B, n_mels, T) with n_mels, T >= 24, got " +
              (spec.defined() ? shape_str(spec.sizes().vec()) : std::string("nothing")));
  const int64_t B = spec.size(0);
  require(pre_poses.defined() && pre_poses.dim() == 3 && pre_poses.size(0) == B && pre_poses.size(1) == o.n_pre_poses() &&
              pre_poses.size(2) == o.pose_dim(),
          "speech2gesture seed poses",
          "expected (B, " + std::to_string(o.n_pre_poses()) + ", " + std::to_string(o.pose_dim()) + ")");
  Speech2GestureOutput r;
  r.first_net = first_net->forward(spec.unsqueeze(1).to(torch::kFloat32));
  torch::Tensor x1;
  namespace F = torch::nn::functional;
  if (o.frames_from_mel_axis()) {
    x1 = F::interpolate(r.first_net, F::InterpolateFuncOptions()
                                         .size(std::vector<int64_t>{o.n_frames(), 1})
                                         .mode(torch::kBilinear)
                                         .align_corners(false))
             .squeeze(3);
  } else {
    x1 = F::interpolate(r.first_net, F::InterpolateFuncOptions()
                                         .size(std::vector<int64_t>{1, o.n_frames()})
                                         .mode(torch::kBilinear)
                                         .align_corners(false))
             .squeeze(2);
  }
  std::vector<torch::Tensor> xs{down1->forward(x1)};  // x2
  for (auto& d : down) xs.push_back(d->forward(xs.back()));  // x3..x7
  auto x = xs[5];
  for (int i = 0; i < 5; ++i) x = up[size_t(i)]->forward(x, xs[size_t(4 - i)]);
  r.audio_feat = x;
  r.pre_pose_feat = pre_pose_encoder->forward(pre_poses.reshape({B, -1}));
  auto feat = torch::cat({x, r.pre_pose_feat.unsqueeze(2).expand({B, o.pre_pose_feat(), x.size(2)})}, 1);
  r.poses = final_out(decoder->forward(feat)).transpose(1, 2);
  return r;
}

Speech2GestureDiscriminatorImpl::Speech2GestureDiscriminatorImpl(const Speech2GestureOptions& o) : options(o) {
  const int64_t a = o.width1(), b = o.width2(), c = o.width3();
  net = register_module("net", nn::Sequential(TfConv(TfConvOptions(1, o.pose_dim(), a, 4).stride(2)), lrelu(0.2),
                                              conv_norm_relu(1, a, b, true), conv_norm_relu(1, b, c, false, true, 4, 1),
                                              TfConv(TfConvOptions(1, c, 1, 4))));
}

torch::Tensor Speech2GestureDiscriminatorImpl::forward(const torch::Tensor& x) {
  require(x.defined() && x.dim() == 3 && x.size(1) >= 2 && x.size(2) == options.pose_dim(), "speech2gesture discriminator",
          "expected (B, T >= 2, " + std::to_string(options.pose_dim()) + ")");
  auto d = x.slice(1, 1) - x.slice(1, 0, x.size(1) - 1);
  return net->forward(d.transpose(1, 2));
}

}  // namespace ha2g
