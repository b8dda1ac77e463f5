// Attention Seq2Seq baseline: packed bidirectional GRU encoder, Bahdanau attention decoder.
#include "baselines/seq2seq.h"

#include <cmath>

#include "common/error.h"

namespace ha2g {
namespace nn = torch::nn;

Seq2SeqNetImpl::Seq2SeqNetImpl(const Seq2SeqOptions& o) : options(o) {
  require(o.n_words() >= 3 && o.hidden_size() >= 1 && o.n_layers() >= 1 && o.n_frames() >= 2, "seq2seq",
          "needs n_words >= 3, hidden_size >= 1, n_layers >= 1, n_frames >= 2");
  require(o.n_pre_poses() >= 1 && o.n_pre_poses() <= o.n_frames(), "seq2seq", "n_pre_poses must be in [1, n_frames]");
  const int64_t H = o.hidden_size();
  const double drop = o.n_layers() > 1 ? o.dropout() : 0.0;
  encoder = register_module("encoder", std::make_shared<nn::Module>("EncoderRNN"));
  embedding = encoder->register_module("embedding", nn::Embedding(o.n_words(), o.word_embed_size()));
  encoder_gru = encoder->register_module(
      "gru", nn::GRU(nn::GRUOptions(o.word_embed_size(), H).num_layers(o.n_layers()).dropout(drop).bidirectional(true)));
  decoder = register_module("decoder", std::make_shared<nn::Module>("Generator"));
  decoder_rnn = decoder->register_module("decoder", std::make_shared<nn::Module>("BahdanauAttnDecoderRNN"));
  pre_linear = decoder_rnn->register_module(
      "pre_linear", nn::Sequential(nn::Linear(o.pose_dim() + H, H), nn::BatchNorm1d(H), nn::ReLU()));
  attn = decoder_rnn->register_module("attn", std::make_shared<nn::Module>("Attn"));
  attn_linear = attn->register_module("attn", nn::Linear(2 * H, H));
  attn_v = attn->register_parameter("v", torch::randn({H}) / std::sqrt(double(H)));  // published N(0, 1/√H)
  decoder_gru = decoder_rnn->register_module("gru", nn::GRU(nn::GRUOptions(H, H).num_layers(o.n_layers()).dropout(drop)));
  out = decoder_rnn->register_module("out", nn::Linear(H, o.pose_dim()));
}

Seq2SeqOutput Seq2SeqNetImpl::forward(const torch::Tensor& text, const torch::Tensor& lengths, const torch::Tensor& poses) {
  const auto& o = options;
  const int64_t H = o.hidden_size(), L = o.n_layers();
  require(text.defined() && text.dim() == 2 && text.scalar_type() == torch::kInt64, "seq2seq text",
          "word sequences must be (B, T) int64");
  const int64_t B = text.size(0);
  require(B >= 1 && text.size(1) >= 1, "seq2seq text", "empty batch or sequence");
  require(lengths.defined() && lengths.dim() == 1 && lengths.size(0) == B, "seq2seq lengths", "must be (B,)");
  require(poses.defined() && poses.dim() == 3 && poses.size(0) == B && poses.size(1) >= o.n_pre_poses() &&
              poses.size(2) == o.pose_dim(),
          "seq2seq poses", "expected (B, >= n_pre_poses, " + std::to_string(o.pose_dim()) + ")");
  auto len = lengths.to(torch::kCPU, torch::kInt64).contiguous();
  const int64_t* lp = len.data_ptr<int64_t>();
  for (int64_t b = 0; b < B; ++b) {
    require(lp[b] >= 1 && lp[b] <= text.size(1), "seq2seq lengths", "length outside [1, T]");
    require(b == 0 || lp[b] <= lp[b - 1], "seq2seq lengths", "sequences must be sorted by length (descending)");
  }
  {
    auto mm = torch::aminmax(text);
    require(std::get<0>(mm).item<int64_t>() >= 0 && std::get<1>(mm).item<int64_t>() < o.n_words(), "seq2seq text",
            "word index outside the vocabulary");
  }

  // Encoder: seq-first packed bidirectional GRU; outputs padded back to max(lengths) rows.
  auto emb = embedding(text.transpose(0, 1));
  auto packed = nn::utils::rnn::pack_padded_sequence(emb, len, /*batch_first=*/false, /*enforce_sorted=*/true);
  auto [packed_out, h_n] = encoder_gru->forward_with_packed_input(packed);
  auto padded = std::get<0>(nn::utils::rnn::pad_packed_sequence(packed_out));
  auto enc = padded.slice(2, 0, H) + padded.slice(2, H, 2 * H);  // (T', B, H)
  const int64_t T = enc.size(0);
  Seq2SeqOutput r;
  r.encoder_outputs = enc;
  r.encoder_hidden = h_n;

  torch::Tensor hidden;
  if (o.decoder_init_layer0()) {
    hidden = h_n.slice(0, 0, L);  // published: l0 fwd, l0 bwd, l1 fwd ...
  } else {
    auto hv = h_n.view({L, 2, B, H});
    hidden = hv.select(1, 0) + hv.select(1, 1);
  }
  torch::Tensor mask;  // (B, T) true at padded positions
  if (!o.unmasked_attention())
    mask = torch::arange(T).unsqueeze(0).expand({B, T}) >= len.unsqueeze(1);
  auto enc_bt = enc.transpose(0, 1);  // (B, T, H)
  auto enc_proj_in = enc_bt;
  std::vector<torch::Tensor> outputs{poses.select(1, 0)}, attns;
  auto input = poses.select(1, 0);
  for (int64_t t = 1; t < o.n_frames(); ++t) {
    auto h_last = hidden.select(0, L - 1).unsqueeze(1).expand({B, T, H});
    auto energy = torch::tanh(attn_linear(torch::cat({h_last, enc_proj_in}, 2)));  // (B, T, H)
    auto scores = torch::bmm(attn_v.view({1, 1, H}).expand({B, 1, H}), energy.transpose(1, 2)).squeeze(1);  // (B, T)
    if (mask.defined()) scores = scores.masked_fill(mask.to(scores.device()), -INFINITY);
    auto w = torch::softmax(scores, 1).unsqueeze(1);  // (B, 1, T)
    attns.push_back(w.squeeze(1));
    auto context = torch::bmm(w, enc_bt).squeeze(1);  // (B, H)
    auto rnn_in = pre_linear->forward(torch::cat({input, context}, 1)).unsqueeze(0);
    auto [y, h] = decoder_gru->forward(rnn_in, hidden);
    hidden = h;
    auto step = out(y.squeeze(0));
    outputs.push_back(step);
    input = t < o.n_pre_poses() ? poses.select(1, t) : step;
  }
  r.poses = torch::stack(outputs, 1);
  r.attn = torch::stack(attns, 1);
  return r;
}

}  // namespace ha2g
