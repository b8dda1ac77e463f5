// ModelConfig → baseline network options.
#include "baselines/options.h"

#include "model/ha2g_model.h"

namespace ha2g {

namespace {
double leaky_true_slope(const ModelConfig& cfg) { return cfg.quirks.leaky_relu_true_identity ? 1.0 : 0.01; }
}  // namespace

Seq2SeqOptions seq2seq_options(const ModelConfig& cfg) {
  return Seq2SeqOptions(config_pose_dim(cfg), cfg.n_words)
      .word_embed_size(cfg.wordembed_dim)
      .hidden_size(cfg.hidden_size)
      .n_layers(cfg.n_layers)
      .dropout(cfg.dropout_prob)
      .n_frames(cfg.n_poses)
      .n_pre_poses(cfg.n_pre_poses)
      .decoder_init_layer0(cfg.quirks.seq2seq_decoder_layer0)
      .unmasked_attention(cfg.quirks.seq2seq_unmasked_attention);
}

Speech2GestureOptions speech2gesture_options(const ModelConfig& cfg) {
  return Speech2GestureOptions(config_pose_dim(cfg))
      .n_frames(cfg.n_poses)
      .n_pre_poses(cfg.n_pre_poses)
      .width1(cfg.s2g_width1)
      .width2(cfg.s2g_width2)
      .width3(cfg.s2g_width3)
      .frames_from_mel_axis(cfg.quirks.s2g_frames_from_mel_axis);
}

EmbeddingNetOptions embedding_net_options(const ModelConfig& cfg, EmbedMode mode) {
  return EmbeddingNetOptions(config_pose_dim(cfg), cfg.n_words)
      .mode(mode)
      .word_embed_size(cfg.wordembed_dim)
      .hidden_size(cfg.hidden_size)
      .n_layers(cfg.n_layers)
      .context_gru_hidden(cfg.context_gru_hidden)
      .context_gru_layers(cfg.context_gru_layers)
      .decoder_gru_hidden(cfg.decoder_gru_hidden)
      .decoder_gru_layers(cfg.decoder_gru_layers)
      .n_frames(cfg.n_poses)
      .n_pre_poses(cfg.n_pre_poses)
      .linear_leaky_slope(leaky_true_slope(cfg));
}

FgdNet fgd_net_kind(const AeConfig& cfg) {
  if (cfg.net != FgdNet::kAuto) return cfg.net;
  return cfg.dataset == "ted_gesture" ? FgdNet::kEmbeddingNet : FgdNet::kMotionAE;
}

EmbeddingNetOptions fgd_embedding_options(const AeConfig& cfg) {
  AeConfig c = cfg;
  resolve_config(c);
  return EmbeddingNetOptions(c.pose_dim, 1).mode(EmbedMode::Pose).n_frames(c.n_poses).linear_leaky_slope(c.linear_leaky_slope);
}

TrimodalGenerator make_trimodal_generator(const ModelConfig& cfg) {
  // HA2G's level generator options, on the whole pose (Trimodal is one level over every bone).
  auto o = generator_options(cfg, 0).pose_dim(config_pose_dim(cfg));
  return TrimodalGenerator(o, leaky_true_slope(cfg));
}

Discriminator make_trimodal_discriminator(const ModelConfig& cfg) {
  return make_conv_discriminator(
      DiscriminatorOptions(config_pose_dim(cfg)).n_frames(cfg.n_poses).hidden_size(cfg.conv_dis_hidden).n_layers(cfg.conv_dis_layers),
      leaky_true_slope(cfg));
}

}  // namespace ha2g
