// Checker functions, one per fixture kind, grouped by the area of the system they exercise.
#pragma once
#include "model/config.h"
#include "parity/parity.h"

namespace ha2g::parity {
// The ModelConfig of a fixture: every metadata "config" key that is one of ours (hidden_size, n_layers,
// n_words, n_speakers, dataset, z_type, input_context, dropout_prob, losses, ...) plus the published
// spellings (word_embed_size, spectrogram_window, discriminator_lr, adam_betas); everything else (batch,
// module, function ...) is descriptive. pose_dim and the level count follow the dataset. Validated.
ModelConfig fixture_model_config(const Fixture& f);

// check_audio.cpp — audio front-end vs real librosa 0.8.1
void check_librosa_audio(const Fixture&, Report&);
void check_librosa_filters(const Fixture&, Report&);
// check_pose.cpp — skeleton conversions and dataset window filters
void check_pose_convert(const Fixture&, Report&);
void check_motion_filter(const Fixture&, Report&);
// check_model.cpp — every network
void check_audio_encoder(const Fixture&, Report&);
void check_text_encoder(const Fixture&, Report&);
void check_generator_levels(const Fixture&, Report&);
void check_cascade(const Fixture&, Report&);
void check_discriminator(const Fixture&, Report&);
void check_motion_ae(const Fixture&, Report&);
// check_train.cpp — one training iteration
void check_train_step(const Fixture&, Report&);
// check_infer.cpp — long-audio generation
void check_long_audio(const Fixture&, Report&);
// check_eval.cpp — metrics
void check_frechet(const Fixture&, Report&);
void check_diversity(const Fixture&, Report&);
void check_bc_motion(const Fixture&, Report&);
// check_import.cpp — published checkpoint import
void check_official_checkpoint(const Fixture&, Report&);
// check_baselines.cpp — the paper's baselines and the TED Gesture FGD network (parity/baselines/)
void check_baseline_seq2seq(const Fixture&, Report&);
void check_baseline_speech2gesture(const Fixture&, Report&);
void check_baseline_joint_embed(const Fixture&, Report&);
void check_baseline_trimodal(const Fixture&, Report&);
void check_embedding_net_fgd(const Fixture&, Report&);
}  // namespace ha2g::parity
