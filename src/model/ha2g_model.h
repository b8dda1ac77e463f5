// HA2GModel: the whole HA2G network set built from a ModelConfig (audio encoder, per-level generators,
// the separate contrastive text encoder, the discriminator, optionally the identity encoder) and the
// cascade that runs the levels coarse-to-fine (DESIGN §6.4). State-dict names: audio.*, g1.*..gL.*,
// text.*, dis.* (+ identity.*) followed by the published keys — the naming of our model files.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "model/audio_encoder.h"
#include "model/config.h"
#include "model/discriminator.h"
#include "model/generator.h"
#include "model/gru.h"
#include "model/text_encoder.h"

namespace ha2g {

// Options of generator level `level` (0-based) under a config.
PoseGeneratorOptions generator_options(const ModelConfig& cfg, int level);

struct HA2GModelImpl : torch::nn::Module {
  // Validates the config (n_words, n_speakers must be > 0) and keeps it resolved (resolve_config:
  // pose_dim and the contrastive mode filled in). Published init.
  explicit HA2GModelImpl(const ModelConfig& cfg);
  const ModelConfig& config() const { return cfg_; }
  int n_levels() const { return int(generators.size()); }
  PoseGenerator& generator(int level) { return generators.at(size_t(level)); }  // 0-based
  // Sets the GRU backend of every generator and the discriminator.
  void set_gru_backend(GruBackend b);
  // For inference only: the text encoders' word embeddings that hold equal values share one storage (the
  // published code gives every text encoder the same pretrained table, so imported published models hold
  // seven equal copies: 31 MB each at a 26k-word vocabulary). Returns the bytes given back. Not for a
  // model that will be trained: the tables would then be trained as one.
  int64_t share_equal_embeddings();
  // Audio features for a spectrogram batch (B, n_mels, 69|70): style from speaker ids (identity speaker)
  // or from reference frames (identity frames; frames may be undefined → f_id ~ N(0,I)).
  AudioFeatures encode_audio(const torch::Tensor& spec, const torch::Tensor& vid, const torch::Tensor& ref_frames = {});
  // Per-level audio inputs of the generators after the audio_levels ablation selector.
  std::vector<torch::Tensor> level_audio(const AudioFeatures& f) const;

  HierarchicalWavEncoder audio{nullptr};
  std::vector<PoseGenerator> generators;  // registered as g1..gL
  TextEncoderTCN text{nullptr};           // separate encoder of the contrastive loss
  Discriminator dis{nullptr};
  IdentityEncoder identity{nullptr};      // only when identity: frames

 private:
  ModelConfig cfg_;
};
TORCH_MODULE(HA2GModel);

struct CascadeInput {
  std::vector<torch::Tensor> audio;  // per level (B, T, 32) (HA2GModel::level_audio); unused entries may be undefined
  torch::Tensor text;                // (B, T) int64 word slots (PAD 0)
  // Optional per level (B, T, feat_size): that level's text-encoder output for `text`, computed beforehand
  // (long-audio generation encodes the words of many chunks in one batch); empty = encoded here.
  std::vector<torch::Tensor> text_feat;
  torch::Tensor vid;                 // (B,) int64 speaker ids
  torch::Tensor seed;                // (B, ≥ n_pre_poses, pose_dim) normalized dir vecs; first n_pre_poses frames used
  // Per level (B, z_size) epsilon; missing / undefined entries are drawn N(0, I) by the generator. The
  // policy (ε under quirks.eps_in_eval, seeded draws) is forward_window's (model/forward.h).
  std::vector<torch::Tensor> eps;
};

struct CascadeOutput {
  std::vector<torch::Tensor> out;      // per level (B, T, dim_k)
  std::vector<torch::Tensor> pre_seq;  // per level (B, T, dim_k + 1), what each generator received
  std::vector<torch::Tensor> z, mu, logvar, text_feat;  // per level (undefined when not applicable)
  const torch::Tensor& final_out() const { return out.back(); }  // (B, T, pose_dim)
};

// Runs the levels in order 1..L; quirks.face_column_shift applies to skeletons with face bones
// (TED-Expressive). Shapes are checked (Error naming the input). Callers go through forward_window.
CascadeOutput run_cascade(HA2GModel& model, const CascadeInput& in);
CascadeOutput run_cascade(HA2GModel& model, const CascadeInput& in, const ModelQuirks& quirks);

// pre_seq of level k (0-based) from the seed poses (B, ≥n_pre, pose_dim) and level k−1's output
// (undefined for k = 0). Exposed for training code and tests.
torch::Tensor build_pre_seq(const ModelConfig& cfg, int level, const torch::Tensor& seed, const torch::Tensor& prev_out,
                            int64_t n_frames, const ModelQuirks& quirks);

// (B, T, pose_dim) → level k's columns (B, T, dim_k) (the published slicing of targets).
torch::Tensor level_target(const ModelConfig& cfg, int level, const torch::Tensor& full);

}  // namespace ha2g
