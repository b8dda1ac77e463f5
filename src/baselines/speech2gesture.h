// Speech2Gesture baseline (published model/speech2gesture.py, after Ginosar et al.): 2-D conv encoder of
// the log-mel spectrogram + 1-D U-Net + conv decoder conditioned on the seed poses; a 1-D conv
// discriminator on pose differences. TensorFlow "SAME" padding as published (Conv*_tf).
#pragma once
#include <torch/torch.h>

#include <vector>

#include "model/layers.h"

namespace ha2g {

// Conv1d/Conv2d with TensorFlow padding: "SAME" pads total = max(0, (ceil(in/s)−1)·s + k − in) per axis,
// the odd extra zero at the end, or "VALID" (none). Parameters weight/bias as nn.Conv*d (same init).
struct TfConvOptions {
  TfConvOptions(int64_t dims, int64_t in, int64_t out, int64_t kernel)
      : dims_(dims), in_channels_(in), out_channels_(out), kernel_size_(kernel) {}
  TORCH_ARG(int64_t, dims);  // 1 or 2
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, out_channels);
  TORCH_ARG(int64_t, kernel_size);
  TORCH_ARG(int64_t, stride) = 1;
  TORCH_ARG(bool, same) = true;  // false = VALID
};
struct TfConvImpl : torch::nn::Module {
  explicit TfConvImpl(const TfConvOptions& o);
  void reset() {}
  torch::Tensor forward(const torch::Tensor& x);
  TfConvOptions options;
  torch::Tensor weight, bias;
};
TORCH_MODULE(TfConv);

struct Speech2GestureOptions {
  explicit Speech2GestureOptions(int64_t pose_dim) : pose_dim_(pose_dim) {}
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(int64_t, n_frames) = 34;
  TORCH_ARG(int64_t, n_pre_poses) = 4;
  // Channel widths, literals 64 / 128 / 256 in the published classes (config s2g_width1..3).
  TORCH_ARG(int64_t, width1) = 64;
  TORCH_ARG(int64_t, width2) = 128;
  TORCH_ARG(int64_t, width3) = 256;
  TORCH_ARG(int64_t, pre_pose_hidden) = 32;  // pre_pose_encoder Linear → BN(32) → ReLU → Linear(→16)
  TORCH_ARG(int64_t, pre_pose_feat) = 16;
  // Published quirk: the (mel/8−2) × (time/8−2) map is resized to (n_frames, 1), i.e. the frames come from
  // the MEL axis and the time axis collapses to its middle column; false = frames from the time axis.
  TORCH_ARG(bool, frames_from_mel_axis) = true;
};

struct Speech2GestureOutput {
  torch::Tensor poses;          // (B, n_frames, pose_dim)
  torch::Tensor first_net;      // (B, width3, mel', time') 2-D encoder output (debug)
  torch::Tensor audio_feat;     // (B, width3, n_frames) after the U-Net (debug)
  torch::Tensor pre_pose_feat;  // (B, pre_pose_feat)
};

struct UnetUpImpl : torch::nn::Module {
  UnetUpImpl(int64_t in, int64_t out);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& skip);
  Chain conv{nullptr};
};
TORCH_MODULE(UnetUp);

struct Speech2GestureGeneratorImpl : torch::nn::Module {
  explicit Speech2GestureGeneratorImpl(const Speech2GestureOptions& o);
  // spec (B, n_mels, T) log-mel dB (n_mels, T ≥ 24); pre_poses (B, n_pre_poses, pose_dim).
  Speech2GestureOutput forward(const torch::Tensor& spec, const torch::Tensor& pre_poses);
  Speech2GestureOptions options;
  std::shared_ptr<torch::nn::Module> audio_encoder;
  torch::nn::Sequential first_net{nullptr}, down1{nullptr};
  std::vector<Chain> down;                  // down2..down6
  std::vector<UnetUp> up;                   // up1..up5
  torch::nn::Sequential pre_pose_encoder{nullptr}, decoder{nullptr};
  torch::nn::Conv1d final_out{nullptr};
};
TORCH_MODULE(Speech2GestureGenerator);

struct Speech2GestureDiscriminatorImpl : torch::nn::Module {
  explicit Speech2GestureDiscriminatorImpl(const Speech2GestureOptions& o);
  // x (B, T, pose_dim) → (B, 1, L) scores (no sigmoid); differences x[:,1:] − x[:,:-1] are taken first.
  torch::Tensor forward(const torch::Tensor& x);
  Speech2GestureOptions options;
  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(Speech2GestureDiscriminator);

}  // namespace ha2g
