// ModelConfig: every hyper-parameter of a HA2G run (the published YAML keys plus ours), one field list
// driving YAML parsing, printing, JSON (stored in model files) and the `--help` text of a config.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ha2g {

struct Skeleton;

// Switches for the published quirks (DESIGN §12). Defaults reproduce the published code; `false` is the
// fixed behaviour. X(name, default, help).
#define HA2G_QUIRK_FIELDS(X)                                                                               \
  X(face_column_shift, true,                                                                               \
    "cascade: copy the 5 face bones one column right (published, TED-Expressive only); false = aligned")   \
  X(spec_slice_bins_quirk, true,                                                                           \
    "inference: spectrogram slice start computed with the mel-bin count (published); false = frame count") \
  X(eps_in_eval, true, "speaker VAE samples eps ~ N(0,I) in eval too (published); false = eps 0 (use mu)") \
  X(shared_word_embedding, true,                                                                           \
    "published checkpoint import: every level uses level 6's word embedding (published loader)")           \
  X(speaker0_random, true, "inference: speaker id 0 means 'none given' -> random speaker (published)")     \
  X(fgd_leaky_slope1, true, "FGD net: LeakyReLU after the Linear layers has slope 1.0 (published); false = 0.2") \
  X(diversity_batch_pairs, true, "diversity: pair the same row of two batches (published); false = 500 random pairs") \
  X(bc_add_mean, true, "BC: joint angles on out + mean_dir_vec (published code); false = without the mean")

struct ModelQuirks {
#define HA2G_X_QUIRK(name, def, help) bool name = def;
  HA2G_QUIRK_FIELDS(HA2G_X_QUIRK)
#undef HA2G_X_QUIRK
};

// X(type, name, default, help). Types: std::string, int64_t, double, bool, std::vector<double>.
// The first block is the published configargparse keys (parse_args.py, config*/hierarchy.yml) with the
// published TED-Expressive values as defaults; the second block is ours.
#define HA2G_CONFIG_FIELDS(X)                                                                               \
  X(std::string, name, "ted_expressive_hierarchy", "run name")                                              \
  X(std::string, train_data_path, "", "training dataset (LMDB folder)")                                     \
  X(std::string, val_data_path, "", "validation dataset")                                                   \
  X(std::string, test_data_path, "", "test dataset")                                                        \
  X(std::string, model_save_path, "", "output folder for checkpoints and logs")                             \
  X(std::string, pose_representation, "3d_vec", "pose representation (published: 3d_vec only)")             \
  X(std::vector<double>, mean_dir_vec, {}, "mean direction vector (3*bones); empty = the skeleton's table") \
  X(std::vector<double>, mean_pose, {}, "mean pose (3*joints); empty = the skeleton's table")               \
  X(int64_t, random_seed, -1, "random seed; -1 = nondeterministic")                                         \
  X(bool, save_result_video, true, "render sample videos during training")                                  \
  X(std::string, wordembed_path, "", "fastText .bin/.vec word vectors")                                     \
  X(int64_t, wordembed_dim, 300, "word embedding size")                                                     \
  X(bool, freeze_wordembed, false, "keep the word embeddings fixed in training")                            \
  X(std::string, model, "hierarchy", "model kind (hierarchy = HA2G)")                                       \
  X(int64_t, epochs, 100, "training epochs")                                                                \
  X(int64_t, batch_size, 96, "training batch size")                                                         \
  X(double, dropout_prob, 0.3, "dropout of the generator GRUs and TCN blocks")                              \
  X(int64_t, n_layers, 4, "GRU layers and TCN blocks")                                                      \
  X(int64_t, hidden_size, 300, "GRU hidden size and TCN channels")                                          \
  X(std::string, z_type, "speaker", "speaker | random | none")                                              \
  X(std::string, input_context, "both", "both | audio | text | none")                                       \
  X(int64_t, motion_resampling_framerate, 15, "pose frame rate (fps)")                                      \
  X(int64_t, n_poses, 34, "frames per window")                                                              \
  X(int64_t, n_pre_poses, 4, "seed frames per window")                                                      \
  X(int64_t, subdivision_stride, 10, "window stride when building the dataset")                             \
  X(int64_t, loader_workers, 4, "data loader threads")                                                      \
  X(int64_t, pose_dim, 126, "pose vector size (126 TED-Expressive, 27 TED Gesture)")                        \
  X(int64_t, latent_dim, 128, "motion autoencoder latent size")                                             \
  X(int64_t, GAN_noise_size, 0, "unused by HA2G (published key)")                                           \
  X(double, learning_rate, 0.0005, "Adam learning rate (generators, audio and text encoders)")              \
  X(double, discriminator_lr_weight, 0.2, "discriminator lr = learning_rate * this")                        \
  X(double, loss_regression_weight, 250.0, "Huber reconstruction weight")                                   \
  X(double, loss_gan_weight, 5.0, "GAN loss weight")                                                        \
  X(double, loss_kld_weight, 0.1, "KL divergence weight")                                                   \
  X(double, loss_reg_weight, 0.05, "diversity regularisation weight")                                       \
  X(int64_t, loss_warmup, 10, "epochs before the GAN terms start (D step iff epoch > warmup)")              \
  X(double, loss_contrastive_pos_weight, 0.2, "audio-text contrastive weight (f_high)")                     \
  X(double, loss_contrastive_neg_weight, 0.005, "negative contrastive weight (f_low, subtracted)")          \
  X(double, loss_physical_weight, 0.01, "physical (joint angle) loss weight")                               \
  X(double, mse_loss_weight, 50.0, "unused by HA2G (published key)")                                        \
  X(double, cos_loss_weight, 50.0, "unused by HA2G (published key)")                                        \
  X(double, static_loss_weight, 50.0, "unused by HA2G (published key)")                                     \
  X(double, motion_loss_weight, 50.0, "unused by HA2G (published key)")                                     \
  X(int64_t, g_update_step, 5, "unused by HA2G (published key)")                                            \
  X(std::string, eval_net_path, "", "FGD feature network (motion autoencoder) file")                        \
  /* ---- ours ---- */                                                                                      \
  X(std::string, dataset, "ted_expressive", "skeleton / dataset: ted_expressive | ted_gesture")             \
  X(int64_t, n_levels, 0, "motion hierarchy levels; 0 = the skeleton's (6 or 3); must match unless holistic") \
  X(bool, holistic, false, "ablation: a single level generating all bones (no hierarchy)")                  \
  X(std::string, audio_levels, "all", "audio features per level: all (style-blended) | high | mid | low")   \
  X(std::string, identity, "speaker", "style coordinator input: speaker (published, id embedding) | frames (paper, ResNet-18 over reference frames)") \
  X(int64_t, n_ref_frames, 4, "identity=frames: reference frames M")                                        \
  X(int64_t, id_image_size, 112, "identity=frames: reference frame size (square RGB)")                     \
  X(int64_t, z_size, 16, "speaker VAE latent size")                                                         \
  X(int64_t, speaker_embed_size, 16, "speaker embedding size")                                              \
  X(int64_t, feat_size, 32, "audio / text feature size per frame")                                          \
  X(int64_t, n_mels, 128, "mel bands of the audio input")                                                   \
  X(int64_t, spec_frames, 70, "spectrogram frames per window (69 or 70 accepted)")                          \
  X(int64_t, n_words, 0, "word vocabulary size (0 = from the dataset)")                                     \
  X(int64_t, n_speakers, 0, "speaker vocabulary size incl. unused row 0 (0 = from the dataset)")             \
  X(double, adam_beta1, 0.5, "Adam beta1")                                                                  \
  X(double, adam_beta2, 0.999, "Adam beta2")                                                                \
  X(int64_t, checkpoint_every, 10, "save a checkpoint every N epochs (besides the best FGD)")              \
  X(int64_t, eval_batch_size, 32, "evaluation batch size (published eval: 32)")

struct ModelConfig {
#define HA2G_X_FIELD(type, name, def, help) type name = def;
  HA2G_CONFIG_FIELDS(HA2G_X_FIELD)
#undef HA2G_X_FIELD
  ModelQuirks quirks;  // YAML/JSON key "quirks" (a map)
};

// Visits every field: v(name, field&, help) — quirks are visited as "quirks.<name>".
template <class C, class V>
void visit_config_fields(C& cfg, V&& v) {
#define HA2G_X_VISIT(type, name, def, help) v(#name, cfg.name, help);
  HA2G_CONFIG_FIELDS(HA2G_X_VISIT)
#undef HA2G_X_VISIT
#define HA2G_X_VISITQ(name, def, help) v("quirks." #name, cfg.quirks.name, help);
  HA2G_QUIRK_FIELDS(HA2G_X_VISITQ)
#undef HA2G_X_VISITQ
}

// YAML (strict: an unknown key → Error naming the key and the file; a wrong type names key and file).
// Keys absent from the file keep the defaults above. Validates the result.
ModelConfig load_model_config(const std::string& yaml_path);
ModelConfig parse_model_config(const std::string& yaml_text, const std::string& source);
// "key=value" overrides (e.g. from the CLI: --set hidden_size=64, --set quirks.face_column_shift=false).
void apply_config_override(ModelConfig& cfg, const std::string& key_eq_value, const std::string& source = "--set");
// YAML text of every field (with the help as comments), re-parseable by parse_model_config.
std::string config_to_yaml(const ModelConfig& cfg);
// One line per key: name, type, default, help (the `--help` text of a config).
std::string config_help();
// JSON object with every field (quirks as a nested object); strict reader (unknown key → Error).
nlohmann::json config_to_json(const ModelConfig& cfg);
ModelConfig config_from_json(const nlohmann::json& j, const std::string& source);
// Error naming the offending key when a value is out of range or inconsistent (z_type, input_context,
// dataset, sizes, pose_dim vs dataset, n_levels vs skeleton...).
void validate_config(const ModelConfig& cfg, const std::string& source = "config");

// Derived values.
const Skeleton& config_skeleton(const ModelConfig& cfg);               // from `dataset`
int num_levels(const ModelConfig& cfg);                                // 1 if holistic, else skeleton levels
std::vector<std::vector<int>> config_level_bones(const ModelConfig& cfg);  // bone lists per level
std::vector<int64_t> config_level_dims(const ModelConfig& cfg);        // 3·bones per level
int64_t generator_input_size(const ModelConfig& cfg, int64_t level_dim);  // GRU input size of a level

}  // namespace ha2g
