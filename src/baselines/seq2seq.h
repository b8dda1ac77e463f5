// Attention Seq2Seq baseline (published model/seq2seq_net.py, Seq2SeqNet): bidirectional GRU word encoder,
// Bahdanau-attention GRU pose decoder run one frame at a time. Text only (word sequences with SOS/EOS).
// Parameter names are the published ones (encoder.gru.*, decoder.decoder.attn.v, ...).
#pragma once
#include <torch/torch.h>

namespace ha2g {

struct Seq2SeqOptions {
  Seq2SeqOptions(int64_t pose_dim, int64_t n_words) : pose_dim_(pose_dim), n_words_(n_words) {}
  TORCH_ARG(int64_t, pose_dim);
  TORCH_ARG(int64_t, n_words);
  TORCH_ARG(int64_t, word_embed_size) = 300;
  TORCH_ARG(int64_t, hidden_size) = 200;
  TORCH_ARG(int64_t, n_layers) = 2;
  TORCH_ARG(double, dropout) = 0.1;  // both GRUs (published args.dropout_prob)
  TORCH_ARG(int64_t, n_frames) = 34;
  TORCH_ARG(int64_t, n_pre_poses) = 4;
  // Quirks (published defaults): the decoder starts from encoder h_n[:n_layers] (layer 0 fwd, layer 0 bwd,
  // layer 1 fwd ...); false = layer l starts from the sum of encoder layer l's two directions.
  TORCH_ARG(bool, decoder_init_layer0) = true;
  // Attention over every padded position (published); false = padded positions masked out.
  TORCH_ARG(bool, unmasked_attention) = true;
};

struct Seq2SeqOutput {
  torch::Tensor poses;            // (B, n_frames, pose_dim); frame 0 = the input's frame 0
  torch::Tensor encoder_outputs;  // (T, B, H) sum of the two directions
  torch::Tensor encoder_hidden;   // (2·n_layers, B, H)
  torch::Tensor attn;             // (B, n_frames − 1, T) attention of decoder steps 1..n_frames−1
};

struct Seq2SeqNetImpl : torch::nn::Module {
  explicit Seq2SeqNetImpl(const Seq2SeqOptions& o);
  // text (B, T) int64 [SOS, words, EOS] zero-padded, sorted by length descending; lengths (B,) int64;
  // poses (B, n_frames, pose_dim): frames 0..n_pre_poses−1 seed the decoder (the rest is not read).
  Seq2SeqOutput forward(const torch::Tensor& text, const torch::Tensor& lengths, const torch::Tensor& poses);
  Seq2SeqOptions options;
  std::shared_ptr<torch::nn::Module> encoder, decoder, decoder_rnn, attn;  // decoder_rnn = decoder.decoder
  torch::nn::Embedding embedding{nullptr};       // encoder.embedding
  torch::nn::GRU encoder_gru{nullptr};           // encoder.gru (seq-first, bidirectional)
  torch::nn::Sequential pre_linear{nullptr};     // decoder.decoder.pre_linear: Linear, BN, ReLU
  torch::nn::Linear attn_linear{nullptr};        // decoder.decoder.attn.attn
  torch::Tensor attn_v;                          // decoder.decoder.attn.v
  torch::nn::GRU decoder_gru{nullptr};           // decoder.decoder.gru (seq-first)
  torch::nn::Linear out{nullptr};                // decoder.decoder.out
};
TORCH_MODULE(Seq2SeqNet);

}  // namespace ha2g
