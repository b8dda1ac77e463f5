// One level of the HA2G pose generator (DESIGN §6.3): own text encoder, speaker VAE with caller-controlled
// epsilon, bidirectional GRU with summed directions, MLP head. Published name Hierarchical_PoseGenerator.
#pragma once
#include <torch/torch.h>

#include <string>

#include "model/config.h"
#include "model/gru.h"
#include "model/text_encoder.h"

namespace ha2g {

struct PoseGeneratorOptions {
  PoseGeneratorOptions(int64_t pose_dim, int64_t n_words, int64_t n_speakers)
      : pose_dim_(pose_dim), n_words_(n_words), n_speakers_(n_speakers) {}
  TORCH_ARG(int64_t, pose_dim);        // this level's pose vector size (3 · bones)
  TORCH_ARG(int64_t, n_words);
  TORCH_ARG(int64_t, n_speakers);      // speaker vocabulary size (row 0 unused)
  TORCH_ARG(int64_t, word_embed_size) = 300;
  TORCH_ARG(int64_t, hidden_size) = 300;
  TORCH_ARG(int64_t, n_layers) = 4;    // GRU layers and TCN blocks
  TORCH_ARG(double, dropout) = 0.3;    // GRU between layers and TCN blocks
  TORCH_ARG(InputContext, input_context) = InputContext::kBoth;
  TORCH_ARG(ZType, z_type) = ZType::kSpeaker;
  TORCH_ARG(int64_t, z_size) = 16;
  TORCH_ARG(int64_t, speaker_embed_size) = 16;
  TORCH_ARG(int64_t, feat_size) = 32;
};

struct GeneratorOutput {
  torch::Tensor out;        // (B, T, pose_dim)
  torch::Tensor z;          // (B, z_size) or undefined (z_type none)
  torch::Tensor mu, logvar; // (B, z_size) or undefined (z_type random / none)
  torch::Tensor text_feat;  // (B, T, feat) or undefined (input_context audio / none)
};

struct PoseGeneratorImpl : torch::nn::Module {
  explicit PoseGeneratorImpl(const PoseGeneratorOptions& o);
  // pre_seq (B,T,pose_dim+1); text (B,T) int64; audio (B,T,feat) (may be undefined unless used);
  // vid (B,) int64 (needed for z_type speaker); eps (B,z_size): z = mu + eps·exp(0.5·logvar) for
  // z_type speaker, z = eps for random; when undefined eps ~ N(0, I) is drawn here. text_feat
  // (B,T,feat), when given, is text_encoder(text) computed beforehand (then `text` is not read).
  GeneratorOutput forward(const torch::Tensor& pre_seq, const torch::Tensor& text, const torch::Tensor& audio,
                          const torch::Tensor& vid, const torch::Tensor& eps = {}, const torch::Tensor& text_feat = {});
  int64_t input_size() const { return in_size; }
  PoseGeneratorOptions options;
  int64_t in_size = 0;
  GruBackend gru_backend = GruBackend::Auto;
  TextEncoderTCN text_encoder{nullptr};
  torch::nn::Sequential speaker_embedding{nullptr};  // Embedding, Linear (z_type speaker)
  torch::nn::Linear speaker_mu{nullptr}, speaker_logvar{nullptr};
  torch::nn::GRU gru{nullptr};
  torch::nn::Sequential out{nullptr};  // Linear(H, H/2), LeakyReLU(0.01), Linear(H/2, pose_dim)
};
TORCH_MODULE(PoseGenerator);

}  // namespace ha2g
