// One generator level: text encoder, speaker VAE, bidirectional GRU with summed directions, MLP head.
#include "model/generator.h"

#include "common/error.h"

namespace ha2g {

PoseGeneratorImpl::PoseGeneratorImpl(const PoseGeneratorOptions& o) : options(o) {
  const auto ctx = o.input_context();
  in_size = o.pose_dim() + 1;
  if (ctx == InputContext::kBoth) in_size += 2 * o.feat_size();
  else if (ctx != InputContext::kNone) in_size += o.feat_size();
  // Published: the text encoder exists whatever the context (and its output is ignored for 'audio').
  text_encoder = register_module(
      "text_encoder", TextEncoderTCN(TextEncoderTCNOptions(o.n_words(), o.hidden_size(), o.n_layers())
                                         .embed_size(o.word_embed_size())
                                         .dropout(o.dropout())
                                         .out_size(o.feat_size())));
  if (o.z_type() != ZType::kNone) {
    in_size += o.z_size();
    if (o.z_type() == ZType::kSpeaker) {
      require(o.n_speakers() >= 1, "generator", "n_speakers must be >= 1 for z_type speaker");
      speaker_embedding = register_module(
          "speaker_embedding", torch::nn::Sequential(torch::nn::Embedding(o.n_speakers(), o.speaker_embed_size()),
                                                     torch::nn::Linear(o.speaker_embed_size(), o.z_size())));
      speaker_mu = register_module("speaker_mu", torch::nn::Linear(o.z_size(), o.z_size()));
      speaker_logvar = register_module("speaker_logvar", torch::nn::Linear(o.z_size(), o.z_size()));
    }
  }
  gru = register_module("gru", torch::nn::GRU(torch::nn::GRUOptions(in_size, o.hidden_size())
                                                  .num_layers(o.n_layers())
                                                  .batch_first(true)
                                                  .bidirectional(true)
                                                  .dropout(o.n_layers() > 1 ? o.dropout() : 0.0)));
  out = register_module("out", torch::nn::Sequential(torch::nn::Linear(o.hidden_size(), o.hidden_size() / 2),
                                                     torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.01)),
                                                     torch::nn::Linear(o.hidden_size() / 2, o.pose_dim())));
}

GeneratorOutput PoseGeneratorImpl::forward(const torch::Tensor& pre_seq, const torch::Tensor& text,
                                           const torch::Tensor& audio, const torch::Tensor& vid,
                                           const torch::Tensor& eps, const torch::Tensor& text_feat) {
  const auto& o = options;
  require(pre_seq.defined() && pre_seq.dim() == 3 && pre_seq.size(2) == o.pose_dim() + 1, "pre_seq",
          "expected (B, T, " + std::to_string(o.pose_dim() + 1) + "), got " +
              (pre_seq.defined() ? shape_str(pre_seq.sizes().vec()) : std::string("nothing")));
  const int64_t B = pre_seq.size(0), T = pre_seq.size(1);
  const auto ctx = o.input_context();
  GeneratorOutput r;
  std::vector<torch::Tensor> parts{pre_seq};
  if (ctx == InputContext::kBoth || ctx == InputContext::kAudio) {
    require(audio.defined() && audio.dim() == 3 && audio.size(0) == B && audio.size(1) == T &&
                audio.size(2) == o.feat_size(),
            "audio feature", "expected (" + std::to_string(B) + ", " + std::to_string(T) + ", " +
                                 std::to_string(o.feat_size()) + "), got " +
                                 (audio.defined() ? shape_str(audio.sizes().vec()) : std::string("nothing")));
    parts.push_back(audio);
  }
  if ((ctx == InputContext::kBoth || ctx == InputContext::kText) && text_feat.defined()) {
    require(text_feat.dim() == 3 && text_feat.size(0) == B && text_feat.size(1) == T &&
                text_feat.size(2) == o.feat_size(),
            "text feature", "expected (" + std::to_string(B) + ", " + std::to_string(T) + ", " +
                                std::to_string(o.feat_size()) + "), got " + shape_str(text_feat.sizes().vec()));
    r.text_feat = text_feat;
    parts.push_back(r.text_feat);
  } else if (ctx == InputContext::kBoth || ctx == InputContext::kText) {
    require(text.defined() && text.dim() == 2 && text.size(0) == B && text.size(1) == T, "text",
            "expected (" + std::to_string(B) + ", " + std::to_string(T) + ") word indices, got " +
                (text.defined() ? shape_str(text.sizes().vec()) : std::string("nothing")));
    r.text_feat = text_encoder(text);
    parts.push_back(r.text_feat);
  }
  if (o.z_type() != ZType::kNone) {
    if (eps.defined())
      require(eps.dim() == 2 && eps.size(0) == B && eps.size(1) == o.z_size(), "eps",
              "expected (" + std::to_string(B) + ", " + std::to_string(o.z_size()) + "), got " +
                  shape_str(eps.sizes().vec()));
    if (o.z_type() == ZType::kSpeaker) {
      require(vid.defined() && vid.dim() == 1 && vid.size(0) == B && vid.scalar_type() == torch::kInt64, "vid",
              "expected (" + std::to_string(B) + ",) int64 speaker ids");
      if (B > 0) {
        auto mm = torch::aminmax(vid);
        const int64_t lo = std::get<0>(mm).item<int64_t>(), hi = std::get<1>(mm).item<int64_t>();
        require(lo >= 0 && hi < o.n_speakers(), "vid",
                "speaker id " + std::to_string(lo < 0 ? lo : hi) + " outside [0, " + std::to_string(o.n_speakers()) + ")");
      }
      auto ctxv = speaker_embedding->forward(vid);
      r.mu = speaker_mu(ctxv);
      r.logvar = speaker_logvar(ctxv);
      auto std_ = torch::exp(0.5 * r.logvar);
      auto e = eps.defined() ? eps.to(std_.options()) : torch::randn_like(std_);
      r.z = r.mu + e * std_;
    } else {
      r.z = eps.defined() ? eps.to(pre_seq.options()) : torch::randn({B, o.z_size()}, pre_seq.options());
    }
    parts.push_back(r.z.unsqueeze(1).expand({B, T, o.z_size()}));
  }
  auto in = parts.size() == 1 ? pre_seq : torch::cat(parts, 2);
  auto h = sum_directions(run_gru(gru, in, gru_backend), o.hidden_size());
  r.out = out->forward(h.reshape({-1, o.hidden_size()})).reshape({B, T, o.pose_dim()});
  return r;
}

}  // namespace ha2g
