// Joint Embedding / TED Gesture FGD network (published EmbeddingNet, ContextEncoder, PoseDecoderGRU).
#include "baselines/embedding_net.h"

#include "common/error.h"
#include "model/gru.h"
#include "model/layers.h"

namespace ha2g {
namespace nn = torch::nn;

ContextEncoderImpl::ContextEncoderImpl(const EmbeddingNetOptions& o) {
  text_encoder = register_module("text_encoder", TextEncoderTCN(TextEncoderTCNOptions(o.n_words(), o.hidden_size(), o.n_layers())
                                                                    .embed_size(o.word_embed_size())
                                                                    .dropout(o.tcn_dropout())));
  audio_encoder = register_module("audio_encoder", WavEncoder());
  const int64_t H = o.context_gru_hidden();
  gru = register_module("gru", nn::GRU(nn::GRUOptions(64, H).num_layers(o.context_gru_layers()).batch_first(true)));
  out = register_module("out", nn::Sequential(nn::Linear(H, 128), nn::BatchNorm1d(128), nn::ReLU(), nn::Linear(128, 32)));
  fc_mu = register_module("fc_mu", nn::Linear(32, 32));
  fc_logvar = register_module("fc_logvar", nn::Linear(32, 32));
}

PoseEncoding ContextEncoderImpl::forward(const torch::Tensor& text, const torch::Tensor& wav, const torch::Tensor& eps,
                                         torch::Tensor* text_feat, torch::Tensor* audio_feat) {
  auto t = text_encoder(text);
  auto a = audio_encoder(wav);
  require(a.size(0) == t.size(0) && a.size(1) == t.size(1), "context encoder",
          "audio gives " + std::to_string(a.size(1)) + " frames, text " + std::to_string(t.size(1)));
  if (text_feat) *text_feat = t;
  if (audio_feat) *audio_feat = a;
  auto y = std::get<0>(gru->forward(torch::cat({a, t}, 2)));
  auto h = out->forward(y.select(1, y.size(1) - 1));
  PoseEncoding e;
  e.mu = fc_mu(h);
  e.logvar = fc_logvar(h);
  auto std_ = torch::exp(0.5 * e.logvar);
  if (eps.defined())
    require(eps.sizes() == std_.sizes(), "context eps", "expected " + shape_str(std_.sizes().vec()));
  e.z = e.mu + (eps.defined() ? eps.to(std_.options()) : torch::randn_like(std_)) * std_;
  return e;
}

PoseDecoderGRUImpl::PoseDecoderGRUImpl(const EmbeddingNetOptions& o) : options(o) {
  const int64_t H = o.decoder_gru_hidden();
  require(H >= 2, "pose decoder", "decoder_gru_hidden must be >= 2");
  pre_pose_net = register_module("pre_pose_net", nn::Sequential(nn::Linear(o.pose_dim() * o.n_pre_poses(), 32),
                                                                nn::BatchNorm1d(32), nn::ReLU(), nn::Linear(32, 32)));
  gru = register_module("gru", nn::GRU(nn::GRUOptions(64, H)
                                           .num_layers(o.decoder_gru_layers())
                                           .batch_first(true)
                                           .bidirectional(true)
                                           .dropout(o.decoder_gru_layers() > 1 ? o.decoder_gru_dropout() : 0.0)));
  out = register_module("out", nn::Sequential(nn::Linear(H, H / 2), lrelu(o.linear_leaky_slope()), nn::Linear(H / 2, o.pose_dim())));
}

torch::Tensor PoseDecoderGRUImpl::forward(const torch::Tensor& latent, const torch::Tensor& pre_poses) {
  const auto& o = options;
  require(pre_poses.defined() && pre_poses.dim() == 3 && pre_poses.size(1) == o.n_pre_poses() && pre_poses.size(2) == o.pose_dim(),
          "pose decoder seed poses", "expected (B, " + std::to_string(o.n_pre_poses()) + ", " + std::to_string(o.pose_dim()) + ")");
  const int64_t B = pre_poses.size(0), H = o.decoder_gru_hidden();
  auto feat = torch::cat({pre_pose_net->forward(pre_poses.reshape({B, -1})), latent}, 1);
  feat = feat.unsqueeze(1).expand({B, o.n_frames(), feat.size(1)}).contiguous();
  auto y = sum_directions(run_gru(gru, feat), H);
  return out->forward(y.reshape({-1, H})).view({B, o.n_frames(), -1});
}

EmbeddingNetImpl::EmbeddingNetImpl(const EmbeddingNetOptions& o) : options(o) {
  require(o.n_frames() == 34, "embedding net", "only 34-frame windows are supported");
  const double s = o.linear_leaky_slope();
  if (o.mode() != EmbedMode::Pose) context_encoder = register_module("context_encoder", ContextEncoder(o));
  pose_encoder = register_module("pose_encoder", PoseEncoderConv(PoseEncoderConvOptions(o.pose_dim()).linear_leaky_slope(s)));
  if (o.mode() != EmbedMode::Pose)
    decoder_gru = register_module("decoder", PoseDecoderGRU(o));
  else
    decoder_conv = register_module("decoder", PoseDecoderConv(PoseDecoderConvOptions(o.pose_dim()).linear_leaky_slope(s)));
}

EmbeddingOutput EmbeddingNetImpl::forward(const EmbeddingInputs& in, std::optional<EmbedMode> mode_in) {
  EmbeddingOutput r;
  if (context_encoder && in.text.defined() && in.wav.defined())
    r.context = context_encoder->forward(in.text, in.wav, in.context_eps, &r.text_feat, &r.audio_feat);
  if (in.poses.defined()) r.pose = pose_encoder->forward(in.poses);
  EmbedMode mode = mode_in.value_or(options.mode());
  if (mode == EmbedMode::Random) {
    double draw = in.draw;
    if (draw < 0) draw = torch::rand({1}, torch::kFloat64).item<double>();  // torch's (seeded) generator
    mode = draw > 0.5 ? EmbedMode::Speech : EmbedMode::Pose;
  }
  r.used = mode;
  const torch::Tensor& latent = mode == EmbedMode::Speech ? r.context.z : r.pose.z;
  require(latent.defined(), "embedding net", mode == EmbedMode::Speech ? "speech mode needs text and audio"
                                                                       : "pose mode needs poses");
  r.out_poses = decoder_gru ? decoder_gru->forward(latent, in.pre_poses) : decoder_conv->forward(latent);
  return r;
}

}  // namespace ha2g
