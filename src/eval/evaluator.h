// The evaluation protocol (DESIGN §9, §14 "Evaluation protocol"): generate every window of a split with
// ground-truth seed poses, then FGD, Beat Consistency (both angle variants, optional threshold sweep),
// Diversity and the L1 reconstruction loss; and BC of any motion against its audio (evaluate-motion).
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "audio/features.h"
#include "baselines/baseline_model.h"
#include "baselines/feature_net.h"
#include "eval/beat.h"
#include "eval/metrics.h"
#include "model/config.h"
#include "model/discriminator.h"
#include "model/forward.h"
#include "model/ha2g_model.h"
#include "text/vocab.h"

namespace ha2g::data {
class Dataset;
struct Batch;
}

namespace ha2g::eval {

struct EvalOptions {
  std::string split = "val";      // published: the validation split
  int64_t batch_size = 0;         // 0 = the config's eval_batch_size (published 32)
  bool drop_last = true;          // published: the last partial batch is dropped
  int64_t limit = 0;              // use only the first N windows of the split (0 = all)
  uint64_t seed = 0;              // speakers, ε and the diversity draws
  int64_t speaker = -1;           // ≥ 1: every window gets this speaker id; −1: uniform over 1..n_spk−1 (published)
  // Published quirk switches that matter here (DESIGN §12), normally taken from the model's config:
  ModelQuirks quirks;             // eps_in_eval, bc_add_mean (headline BC variant), diversity_batch_pairs, ...
  double bc_threshold = 0.03;
  double bc_sigma = 0.1;
  bool bc_sweep = false;          // thresholds 0.01..0.30 step 0.01, both variants
  int64_t diversity_pairs = 500;  // seed §7.3
  int64_t diversity_groups = 10;
  FrechetOptions frechet;
  OnsetOptions onsets;            // librosa 0.8.1 onset detection on each window's audio
  int workers = 2;                // data loader threads
  bool progress = true;
  torch::Device device = torch::kCPU;
};

struct EvalReport {
  std::string split;
  int64_t windows = 0, batches = 0, batch_size = 0;
  FrechetResult fgd;
  double feat_dist = 0;               // mean L1 between real and generated features (published feat_dist)
  double l1 = 0;                      // published validation loss: L1 of the final level vs the target
  BeatAccumulator bc_with_mean, bc_without_mean;
  bool bc_headline_with_mean = true;  // which variant "bc" reports (quirks.bc_add_mean)
  DiversityResult diversity_random;   // seed §7.3: 500 random pairs × 10 seeds
  double diversity_batch = 0;         // published batch pairing
  bool diversity_headline_batch = true;  // which one "diversity" reports (quirks.diversity_batch_pairs)
  std::vector<SweepPoint> sweep;      // empty unless requested
  double seconds = 0;
  nlohmann::json settings;            // options and model facts recorded in the JSON

  double bc() const { return (bc_headline_with_mean ? bc_with_mean : bc_without_mean).value(); }
  double diversity() const { return diversity_headline_batch ? diversity_batch : diversity_random.mean; }
  nlohmann::json to_json() const;
  std::string table() const;  // terminal table
};

// The published evaluation protocol's generation of one batch of dataset windows (DESIGN §14): the
// ground-truth seed poses, one speaker per window uniform over 1..n_spk−1 (or `speaker` when ≥ 0), ε by
// quirks.eps_in_eval, all drawn from `gen` in that order. The caller puts the model in eval mode; used by
// `ha2g evaluate` and by the trainer's validation alike. Data-parallel validation passes shards > 1: the
// draws are made for the global batch (shards × B) and this process keeps rows shard, shard + shards, …
// (WindowPolicy::draw_stride), so N ranks draw what one process with the global batch draws.
WindowOutput generate_eval_batch(HA2GModel& model, const data::Batch& batch, torch::Generator& gen,
                                 const ModelQuirks& quirks, int64_t speaker = -1, torch::Device device = torch::kCPU,
                                 int64_t shards = 1, int64_t shard = 0);

// A dataset batch as the baselines' inputs, on `device`.
BaselineInputs baseline_inputs(const data::Batch& batch, torch::Device device);
// The baselines' published evaluate_testset call on a batch of dataset windows: the ground-truth seed poses,
// the speakers as for HA2G (uniform over 1..n_spk−1, or `speaker` when ≥ 0; multimodal_context reads them), then
// the VAE epsilons of joint_embedding / multimodal_context, all drawn from `gen`. The caller puts the model in
// eval mode; used by `ha2g evaluate` and the trainer's validation alike.
torch::Tensor generate_baseline_eval_batch(BaselineModel& model, const data::Batch& batch, torch::Generator& gen,
                                           int64_t speaker = -1, torch::Device device = torch::kCPU);

// The vocabulary a dataset's word slots are re-indexed with for a model whose file lists `model_words`
// (null when the dataset's own indices fit the model). Error when they cannot fit.
std::shared_ptr<const Vocab> model_word_vocab(const ModelConfig& cfg, const data::Dataset& ds,
                                              const std::vector<std::string>& model_words);

// The final windows (B, 34, D) some network generates for a batch, drawing from `gen`.
using BatchGenerator = std::function<torch::Tensor(const data::Batch&, torch::Generator&)>;

// Runs the protocol for any network described by `cfg` (its sizes, n_words, n_speakers) generating with
// `generate` (in eval mode). `ae` is the dataset's FGD network (MotionAE or EmbeddingNet: a MotionAE converts
// implicitly). Errors as below.
EvalReport evaluate(const ModelConfig& cfg, const BatchGenerator& generate, const FeatureNet& ae,
                    std::shared_ptr<const data::Dataset> dataset, const std::vector<std::string>& model_words,
                    const EvalOptions& opt);
// Runs the protocol. The model and the autoencoder are put in eval mode. Error (never NaN) on: a split with
// fewer than 2 usable windows, an autoencoder for another pose size, a dataset of another skeleton, a
// speaker id out of range, a word vocabulary that does not fit the model.
EvalReport evaluate(HA2GModel& model, const FeatureNet& ae, std::shared_ptr<const data::Dataset> dataset,
                    const std::vector<std::string>& model_words, const EvalOptions& opt);
EvalReport evaluate(BaselineModel& model, const FeatureNet& ae, std::shared_ptr<const data::Dataset> dataset,
                    const std::vector<std::string>& model_words, const EvalOptions& opt);

// Structural config keys an evaluation config must share with the model (ablation configs: holistic,
// audio_levels, n_pre_poses, ...). Error naming the first differing key.
void require_same_architecture(const ModelConfig& model_cfg, const ModelConfig& eval_cfg, const std::string& where);

// ---- BC of one motion against its audio (ha2g evaluate-motion) ----
struct MotionBCOptions {
  double threshold = 0.03, sigma = 0.1;
  bool sweep = false;
  OnsetOptions onsets;
};
struct MotionBCReport {
  int64_t frames = 0;              // at 15 fps (after resampling)
  double source_fps = 15, duration_s = 0;
  int64_t onsets = 0;              // audio onsets inside the motion's time span
  int64_t onsets_outside = 0;      // onsets after the end of the motion (not scored)
  double audio_duration_s = 0;
  BeatAccumulator with_mean, without_mean;
  int64_t beats_with_mean = 0, beats_without_mean = 0;
  std::vector<SweepPoint> sweep;
  nlohmann::json to_json() const;
};
// `normalized` (T, 3B) model-space vectors at 15 fps; `audio16k` mono 16 kHz samples.
// BC's change-rate statistics are per 15-fps frame (DESIGN §9): the normalized direction vectors (T15, 3B)
// of a motion given as unit bone directions (T, B, 3) and keypoints (T, J, 3) at `fps`. At 15 fps the
// directions are used as they are; otherwise the keypoints are resampled to 15 fps with the published pose
// resampler first. Error for fewer than 2 frames to resample or a rate outside (0, 1000].
torch::Tensor normalized_at_bc_rate(const torch::Tensor& unit_dirs, const torch::Tensor& keypoints, double fps,
                                    const Skeleton& sk);

MotionBCReport motion_bc(const torch::Tensor& normalized, const Skeleton& sk, const std::vector<float>& audio16k,
                         const MotionBCOptions& opt);

}  // namespace ha2g::eval
