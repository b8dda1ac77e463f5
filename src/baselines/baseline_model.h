// One baseline of any kind (model: seq2seq | speech2gesture | joint_embedding | multimodal_context) behind one
// module: its generator ("gen.*") and discriminator ("dis.*", where the kind has one), built from the config,
// and the published evaluation call on a batch of windows. Shared by training, model files and evaluation.
#pragma once
#include <torch/torch.h>

#include "baselines/embedding_net.h"
#include "baselines/seq2seq.h"
#include "baselines/speech2gesture.h"
#include "baselines/trimodal.h"
#include "model/config.h"

namespace ha2g {

// Seq2Seq's word sequences from frame word slots (the published in_text: [SOS, words, EOS] zero-padded):
// each run of equal non-PAD slots is one word; rows sorted by length, longest first, as pack_padded_sequence
// requires. `order` maps sorted row i to batch row order[i].
struct WordSequences {
  torch::Tensor text, lengths, order;
};
WordSequences word_sequences(const torch::Tensor& slots);

// The inputs of one batch of windows; each kind reads only what it uses (docs/baselines.md).
struct BaselineInputs {
  torch::Tensor spec;    // (B, 128, 70) log-mel dB (speech2gesture)
  torch::Tensor audio;   // (B, 36267) 16 kHz waveform (joint_embedding, multimodal_context)
  torch::Tensor words;   // (B, 34) int64 frame word slots (seq2seq derives its word sequences from them)
  torch::Tensor vid;     // (B,) int64 speakers (multimodal_context)
  torch::Tensor poses;   // (B, 34, D) normalized: frames < n_pre_poses seed the generator (the rest is not read)
  // seq2seq: the word sequences themselves (long-audio generation gives every word of the chunk, as the
  // published synthesize.py does); `text` undefined = derived from `words` (word_sequences).
  WordSequences seq;
};

struct BaselineModelImpl : torch::nn::Module {
  // Error when cfg.model is hierarchy (that is HA2GModel) or the config is invalid.
  explicit BaselineModelImpl(const ModelConfig& cfg);
  // The published evaluate_testset call in the current mode: (B, 34, D). eps: the VAE epsilon of the kinds
  // that sample one (joint_embedding context, multimodal_context speaker; drawn when undefined).
  torch::Tensor generate(const BaselineInputs& in, const torch::Tensor& eps = {});
  const ModelConfig& config() const { return cfg_; }
  ModelKind kind() const { return cfg_.model; }
  torch::nn::Module& generator();
  torch::nn::Module* discriminator();  // nullptr for seq2seq and joint_embedding

  Seq2SeqNet seq2seq{nullptr};
  Speech2GestureGenerator s2g{nullptr};
  Speech2GestureDiscriminator s2g_dis{nullptr};
  EmbeddingNet embed{nullptr};
  TrimodalGenerator trimodal{nullptr};
  Discriminator trimodal_dis{nullptr};

 private:
  ModelConfig cfg_;
};
TORCH_MODULE(BaselineModel);

// The method's name in tables, videos and gestures.json: HA2G, Seq2Seq, Speech2Gesture, Joint Embedding, Trimodal.
const char* method_name(ModelKind k);

// The VAE epsilon of `B` windows for BaselineModelImpl::generate, drawn from `gen`: (B, 32) for the joint
// embedding's context z, (B, z_size) for Trimodal's speaker z; undefined for the kinds without one.
torch::Tensor draw_baseline_eps(const ModelConfig& cfg, int64_t B, torch::Generator& gen);

}  // namespace ha2g
