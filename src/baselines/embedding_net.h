// Joint Embedding baseline and TED Gesture FGD network (published model/embedding_net.py, EmbeddingNet):
// a context encoder (text TCN + wave encoder → GRU → VAE head), a conv pose encoder, and a decoder (GRU
// with seed poses for the joint embedding, conv for the pose-only FGD network). Published names
// (context_encoder.*, pose_encoder.*, decoder.*). Sizes that are literals in the published classes
// (ContextEncoder GRU 256 × 2, PoseDecoderGRU 300 × 4) are options, published values by default.
#pragma once
#include <torch/torch.h>

#include <optional>
#include <string>

#include "baselines/wav_encoder.h"
#include "model/pose_conv.h"
#include "model/text_encoder.h"

namespace ha2g {

enum class EmbedMode { Pose, Speech, Random };  // published mode strings 'pose' | 'speech' | 'random'

struct EmbeddingNetOptions {
  EmbeddingNetOptions(int64_t pose_dim, int64_t n_words) : pose_dim_(pose_dim), n_words_(n_words) {}
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(int64_t, n_words);
  // Pose: pose encoder + conv decoder only (the TED Gesture FGD network); otherwise the joint embedding.
  TORCH_ARG(EmbedMode, mode) = EmbedMode::Random;
  TORCH_ARG(int64_t, word_embed_size) = 300;
  TORCH_ARG(int64_t, hidden_size) = 200;        // text TCN channels (args.hidden_size)
  TORCH_ARG(int64_t, n_layers) = 2;             // text TCN blocks (args.n_layers)
  TORCH_ARG(double, tcn_dropout) = 0.3;         // hard-coded default (ContextEncoder passes no dropout)
  TORCH_ARG(int64_t, context_gru_hidden) = 256;
  TORCH_ARG(int64_t, context_gru_layers) = 2;
  TORCH_ARG(int64_t, decoder_gru_hidden) = 300;
  TORCH_ARG(int64_t, decoder_gru_layers) = 4;
  TORCH_ARG(double, decoder_gru_dropout) = 0.3;
  TORCH_ARG(int64_t, n_frames) = 34;
  TORCH_ARG(int64_t, n_pre_poses) = 4;
  // nn.LeakyReLU(True) (= slope 1.0, identity) in the pose encoder/decoders (published); e.g. 0.01 fixed.
  TORCH_ARG(double, linear_leaky_slope) = 1.0;
};

struct ContextEncoderImpl : torch::nn::Module {
  explicit ContextEncoderImpl(const EmbeddingNetOptions& o);
  // text (B, 34) int64 word slots, wav (B, S) → z = mu + eps·exp(0.5·logvar) (eps drawn when undefined).
  PoseEncoding forward(const torch::Tensor& text, const torch::Tensor& wav, const torch::Tensor& eps,
                       torch::Tensor* text_feat = nullptr, torch::Tensor* audio_feat = nullptr);
  TextEncoderTCN text_encoder{nullptr};
  WavEncoder audio_encoder{nullptr};
  torch::nn::GRU gru{nullptr};
  torch::nn::Sequential out{nullptr};
  torch::nn::Linear fc_mu{nullptr}, fc_logvar{nullptr};
};
TORCH_MODULE(ContextEncoder);

struct PoseDecoderGRUImpl : torch::nn::Module {
  explicit PoseDecoderGRUImpl(const EmbeddingNetOptions& o);
  torch::Tensor forward(const torch::Tensor& latent, const torch::Tensor& pre_poses);  // → (B, 34, pose_dim)
  EmbeddingNetOptions options;
  torch::nn::Sequential pre_pose_net{nullptr}, out{nullptr};
  torch::nn::GRU gru{nullptr};
};
TORCH_MODULE(PoseDecoderGRU);

struct EmbeddingOutput {
  PoseEncoding context, pose;  // undefined members when not computed
  torch::Tensor out_poses;     // (B, 34, pose_dim)
  EmbedMode used = EmbedMode::Pose;  // the branch that fed the decoder
  torch::Tensor text_feat, audio_feat;  // context encoder intermediates (debug)
};

struct EmbeddingInputs {
  torch::Tensor text, wav;       // context (joint embedding; may be undefined in pose mode)
  torch::Tensor pre_poses;       // (B, n_pre_poses, pose_dim) (GRU decoder)
  torch::Tensor poses;           // (B, 34, pose_dim) (pose encoder; may be undefined in speech mode)
  torch::Tensor context_eps;     // (B, 32) of the context VAE (drawn when undefined)
  double draw = -1;              // mode Random: the published random.random(); < 0 → drawn here
};

struct EmbeddingNetImpl : torch::nn::Module {
  explicit EmbeddingNetImpl(const EmbeddingNetOptions& o);
  // Published forward(in_text, in_audio, pre_poses, poses, input_mode, variational_encoding=False):
  // `mode` overrides the constructed mode (as input_mode); Random picks speech iff draw > 0.5.
  EmbeddingOutput forward(const EmbeddingInputs& in, std::optional<EmbedMode> mode = std::nullopt);
  bool pose_only() const { return options.mode() == EmbedMode::Pose; }
  EmbeddingNetOptions options;
  ContextEncoder context_encoder{nullptr};  // joint embedding only
  PoseEncoderConv pose_encoder{nullptr};
  PoseDecoderGRU decoder_gru{nullptr};      // "decoder" (joint embedding)
  PoseDecoderConv decoder_conv{nullptr};    // "decoder" (pose mode)
};
TORCH_MODULE(EmbeddingNet);

}  // namespace ha2g
