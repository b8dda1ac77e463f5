// The one way to run HA2G on a window of frames: the audio encoder, the per-level audio inputs and the
// cascade, with an explicit policy for what the published code decides implicitly (ε of the speaker VAEs,
// the speaker draw of the evaluation protocol, the quirks). Generation, training, validation, evaluation
// and the parity checkers all call this; nothing else calls the encoder and the cascade in sequence.
#pragma once
#include <torch/torch.h>

#include <optional>
#include <vector>

#include "model/audio_encoder.h"
#include "model/config.h"
#include "model/ha2g_model.h"

namespace ha2g {

// Audio side of a window: the encoder's features and each level's audio input after the audio_levels
// selector. Computed once when several cascades share it (the training step runs three).
struct WindowAudio {
  AudioFeatures features;
  std::vector<torch::Tensor> levels;  // per level (B, T, feat_size)
};

struct WindowInputs {
  torch::Tensor spec;        // (B, n_mels, spec_frames) log-mel dB; unused when `audio` is given
  torch::Tensor ref_frames;  // identity: frames only (may be undefined → f_id ~ N(0, I))
  std::optional<WindowAudio> audio;  // precomputed audio side (encode_window_audio)
  torch::Tensor text;        // (B, T) int64 word slots (PAD 0)
  std::vector<torch::Tensor> text_feat;  // optional per level (B, T, feat): text already encoded (CascadeInput)
  torch::Tensor vid;         // (B,) int64 speaker ids
  torch::Tensor seed;        // (B, ≥ n_pre_poses, pose_dim) normalized dir vecs; the first n_pre_poses are used
  std::vector<torch::Tensor> eps;  // per level (B, z_size); empty = drawn or zero by the policy
};

// How ε of the speaker VAEs is chosen when the caller gives none.
enum class EpsPolicy {
  Auto,  // drawn N(0, I) when the generators train or quirks.eps_in_eval (published), zeros otherwise
  Draw,  // always drawn
  Zero,  // always zeros (z = mu for z_type speaker)
};

struct WindowPolicy {
  EpsPolicy eps = EpsPolicy::Auto;
  // Draws ε (level by level, (B, z_size) each, in level order) from this CPU generator and moves them to
  // the model's device, so a seed gives the same numbers on every device; null = torch's default
  // generator of the device (training).
  torch::Generator* generator = nullptr;
  // Data-parallel shards: each ε is drawn for the whole global batch (B·draw_stride rows) and this process
  // keeps rows draw_offset, draw_offset + draw_stride, … (its rows of the distributed sampler), so the ranks
  // together use exactly what one process with the global batch draws. Only with `generator`.
  int64_t draw_stride = 1, draw_offset = 0;
  const ModelQuirks* quirks = nullptr;  // null = the model config's quirks
};

struct WindowOutput {
  WindowAudio audio;
  CascadeOutput cascade;
  std::vector<torch::Tensor> eps;  // the ε each level used (undefined for z_type none)
  const torch::Tensor& final_out() const { return cascade.final_out(); }  // (B, T, pose_dim)
};

// Audio encoder (speaker style from `vid`, or reference frames for identity: frames) + level selector.
WindowAudio encode_window_audio(HA2GModel& model, const torch::Tensor& spec, const torch::Tensor& vid,
                                const torch::Tensor& ref_frames = {});

// Runs the window. Shapes are checked (Error naming the input). Module modes (train/eval) are the
// caller's; gradients follow the caller's guards.
WindowOutput forward_window(HA2GModel& model, const WindowInputs& in, const WindowPolicy& policy = {});

// The published evaluation protocol's speaker draw (DESIGN §14): one id per sample, uniform over
// 1..n_speakers−1 (row 0 is unused); zeros when the vocabulary has no real speaker.
torch::Tensor draw_eval_speakers(const ModelConfig& cfg, int64_t batch, torch::Generator& gen);

// Rows offset, offset + stride, … of a (stride·b, …) draw: one process's share of a global batch.
torch::Tensor shard_rows(const torch::Tensor& global, int64_t stride, int64_t offset);

}  // namespace ha2g
