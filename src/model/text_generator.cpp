// Text encoder (weight-normed TCN), one generator level, and the GRU runner with its fast inference path.
#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "model/generator.h"
#include "model/gru.h"
#include "model/text_encoder.h"

namespace ha2g {

// ---------------------------------------------------------------------------------------------------------
// GRU

torch::Tensor sum_directions(const torch::Tensor& out, int64_t hidden) {
  return out.slice(2, 0, hidden) + out.slice(2, hidden, 2 * hidden);
}

namespace {

inline float dot(const float* a, const float* b, int64_t n) {
  // 8 independent partial sums so the compiler can vectorise without reassociation flags.
  float s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0, s7 = 0;
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    s0 += a[i] * b[i];
    s1 += a[i + 1] * b[i + 1];
    s2 += a[i + 2] * b[i + 2];
    s3 += a[i + 3] * b[i + 3];
    s4 += a[i + 4] * b[i + 4];
    s5 += a[i + 5] * b[i + 5];
    s6 += a[i + 6] * b[i + 6];
    s7 += a[i + 7] * b[i + 7];
  }
  float t = 0;
  for (; i < n; ++i) t += a[i] * b[i];
  return ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)) + t;
}

// y (R, N) = x (R, K) · wᵀ + b with w (N, K), all row-major float32. The BLAS that a distribution's
// LibTorch links can be the reference BLAS, whose GEMV/GEMM on these small shapes is far slower than this
// plain kernel; the result differs from BLAS only in summation order.
// Off: with OpenBLAS (scripts/deps.txt) BLAS is ~4x faster than these kernels on this model's shapes.
constexpr bool kPlainKernels = false;

void linear_rows(const float* x, int64_t R, int64_t K, const float* w, const float* b, int64_t N, float* y) {
  const int64_t grain = std::max<int64_t>(1, (int64_t(1) << 17) / std::max<int64_t>(K, 1));
  at::parallel_for(0, R * N, grain, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
      const int64_t r = i / N, j = i % N;
      y[i] = b[j] + dot(x + r * K, w + j * K, K);
    }
  });
}

// One direction of one layer. gi (B, T, 3H) = x·W_ihᵀ + b_ih for all frames; writes h_t into
// out[:, t, off : off + H].
void gru_direction(const torch::Tensor& gi, const torch::Tensor& w_hh, const torch::Tensor& b_hh, bool reverse,
                   torch::Tensor& out, int64_t off) {
  const int64_t B = gi.size(0), T = gi.size(1), H = w_hh.size(1);
  auto h = torch::zeros({B, H}, gi.options());
  auto h_next = torch::empty({B, H}, gi.options());
  auto gh = torch::empty({B, 3 * H}, gi.options());
  const auto w_t = w_hh.t();
  const bool fused = gi.device().is_cpu() && gi.scalar_type() == torch::kFloat32 && w_hh.is_contiguous() &&
                     b_hh.is_contiguous() && gi.is_contiguous();
  for (int64_t s = 0; s < T; ++s) {
    const int64_t t = reverse ? T - 1 - s : s;
    if (fused) {
      torch::addmm_out(gh, b_hh, h, w_t);  // BLAS GEMV/GEMM (OpenBLAS: a dependency of the project)
      // r, z, n gates fused into one pass over (B, H), torch's arithmetic:
      // r = σ(x_r + h_r), z = σ(x_z + h_z), n = tanh(x_n + r·h_n), h' = (1 − z)·n + z·h.
      const float* gip = gi.data_ptr<float>();
      const float* ghp = gh.data_ptr<float>();
      const float* hp = h.data_ptr<float>();
      float* hn = h_next.data_ptr<float>();
      float* op = out.data_ptr<float>();
      const int64_t out_stride_b = out.stride(0), out_stride_t = out.stride(1);
      at::parallel_for(0, B, (B * H >= 32768) ? 1 : B, [&](int64_t b0, int64_t b1) {
        for (int64_t b = b0; b < b1; ++b) {
          const float* x = gip + (b * T + t) * 3 * H;
          const float* g = ghp + b * 3 * H;
          const float* hb = hp + b * H;
          float* hnb = hn + b * H;
          float* ob = op + b * out_stride_b + t * out_stride_t + off;
          for (int64_t j = 0; j < H; ++j) {
            const float r = 1.0f / (1.0f + std::exp(-(x[j] + g[j])));
            const float z = 1.0f / (1.0f + std::exp(-(x[H + j] + g[H + j])));
            const float n = std::tanh(x[2 * H + j] + r * g[2 * H + j]);
            const float v = (1.0f - z) * n + z * hb[j];
            hnb[j] = v;
            ob[j] = v;
          }
        }
      });
      std::swap(h, h_next);
    } else {
      torch::addmm_out(gh, b_hh, h, w_t);
      auto x = gi.select(1, t);
      auto xc = x.chunk(3, 1);
      auto hc = gh.chunk(3, 1);
      auto r = torch::sigmoid(xc[0] + hc[0]);
      auto z = torch::sigmoid(xc[1] + hc[1]);
      auto n = torch::tanh(xc[2] + r * hc[2]);
      h = (1 - z) * n + z * h;
      out.select(1, t).slice(1, off, off + H).copy_(h);
    }
  }
}

}  // namespace

torch::Tensor fast_gru_forward(torch::nn::GRU& gru, const torch::Tensor& x_in) {
  const auto& o = gru->options;
  require(o.batch_first(), "gru", "the fast GRU path needs batch_first");
  require(x_in.dim() == 3 && x_in.size(2) == o.input_size(), "gru",
          "input " + shape_str(x_in.sizes().vec()) + " does not match input size " + std::to_string(o.input_size()));
  const int64_t H = o.hidden_size(), L = o.num_layers();
  const int dirs = o.bidirectional() ? 2 : 1;
  const int64_t B = x_in.size(0), T = x_in.size(1);
  auto params = gru->named_parameters(false);
  torch::Tensor x = x_in.contiguous();
  for (int64_t l = 0; l < L; ++l) {
    auto out = torch::empty({B, T, dirs * H}, x.options());
    const auto flat = x.reshape({B * T, x.size(2)});
    for (int d = 0; d < dirs; ++d) {
      const std::string sfx = "_l" + std::to_string(l) + (d ? "_reverse" : "");
      const auto& w_ih = params["weight_ih" + sfx];
      const auto& w_hh = params["weight_hh" + sfx];
      const auto& b_ih = params["bias_ih" + sfx];
      const auto& b_hh = params["bias_hh" + sfx];
      // All frames' input projections in one matmul.
      torch::Tensor gi;
      if (kPlainKernels && flat.device().is_cpu() && flat.scalar_type() == torch::kFloat32 && w_ih.is_contiguous() &&
          b_ih.is_contiguous() && w_hh.is_contiguous() && b_hh.is_contiguous()) {
        gi = torch::empty({B, T, 3 * H}, flat.options());
        linear_rows(flat.data_ptr<float>(), B * T, flat.size(1), w_ih.data_ptr<float>(), b_ih.data_ptr<float>(), 3 * H,
                    gi.data_ptr<float>());
      } else {
        gi = torch::addmm(b_ih, flat, w_ih.t()).view({B, T, 3 * H});
      }
      gru_direction(gi, w_hh, b_hh, d == 1, out, d * H);
    }
    x = out;
  }
  return x;
}

torch::Tensor run_gru(torch::nn::GRU& gru, const torch::Tensor& x, GruBackend backend) {
  const bool inference = !gru->is_training() && !torch::GradMode::is_enabled();
  if (backend == GruBackend::Fast) {
    require(inference, "gru", "the fast GRU path is for inference only (eval mode, no gradients)");
    return fast_gru_forward(gru, x);
  }
  if (backend == GruBackend::Auto && inference && gru->options.bias()) return fast_gru_forward(gru, x);
  return std::get<0>(gru->forward(x));
}

// ---------------------------------------------------------------------------------------------------------
// Text encoder

WeightNormConv1dImpl::WeightNormConv1dImpl(const WeightNormConv1dOptions& o) : options(o) {
  // torch's default Conv1d init (kaiming_uniform a=√5 → U(±1/√fan_in)), then weight_norm sets g = ‖v‖.
  const double bound = 1.0 / std::sqrt(double(o.in_channels() * o.kernel_size()));
  auto v = torch::empty({o.out_channels(), o.in_channels(), o.kernel_size()}).uniform_(-bound, bound);
  auto g = v.flatten(1).norm(2, 1).view({o.out_channels(), 1, 1});
  weight_g = register_parameter("weight_g", g);
  weight_v = register_parameter("weight_v", v);
  bias = register_parameter("bias", torch::empty({o.out_channels()}).uniform_(-bound, bound));
}

torch::Tensor WeightNormConv1dImpl::weight() const {
  // torch._weight_norm(v, g, 0): v · (g / ‖v‖) with the norm over all dims but 0.
  auto norm = weight_v.flatten(1).norm(2, 1).view({weight_v.size(0), 1, 1});
  return weight_v * (weight_g / norm);
}

torch::Tensor WeightNormConv1dImpl::forward(const torch::Tensor& x) {
  return torch::conv1d(x, weight(), bias, 1, options.padding(), options.dilation());
}

TemporalBlockImpl::TemporalBlockImpl(int64_t in, int64_t out, int64_t kernel, int64_t dilation, double dropout) {
  const int64_t pad = (kernel - 1) * dilation;
  chomp = pad;
  conv1 = register_module("conv1", WeightNormConv1d(WeightNormConv1dOptions(in, out, kernel).dilation(dilation).padding(pad)));
  conv2 = register_module("conv2", WeightNormConv1d(WeightNormConv1dOptions(out, out, kernel).dilation(dilation).padding(pad)));
  dropout1 = register_module("dropout1", torch::nn::Dropout(dropout));
  dropout2 = register_module("dropout2", torch::nn::Dropout(dropout));
  if (in != out) {
    downsample = register_module("downsample", torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, 1)));
    torch::NoGradGuard ng;
    downsample->weight.normal_(0, 0.01);  // published init_weights (the only one that takes effect)
  }
}

torch::Tensor TemporalBlockImpl::forward(const torch::Tensor& x) {
  auto chomped = [&](const torch::Tensor& y) { return chomp > 0 ? y.slice(2, 0, y.size(2) - chomp) : y; };
  auto out = dropout1(torch::relu(chomped(conv1(x))));
  out = dropout2(torch::relu(chomped(conv2(out))));
  auto res = downsample ? downsample(x) : x;
  return torch::relu(out + res);
}

TextEncoderTCNImpl::TextEncoderTCNImpl(const TextEncoderTCNOptions& o) : options(o) {
  require(o.n_words() >= 1, "text encoder", "n_words must be >= 1");
  embedding = register_module("embedding", torch::nn::Embedding(o.n_words(), o.embed_size()));
  tcn = register_module("tcn", std::make_shared<torch::nn::Module>("TemporalConvNet"));
  network = tcn->register_module("network", torch::nn::ModuleList());
  int64_t in = o.embed_size();
  for (int64_t i = 0; i < o.n_layers(); ++i) {
    network->push_back(TemporalBlock(in, o.hidden_size(), o.kernel_size(), int64_t(1) << i, o.dropout()));
    in = o.hidden_size();
  }
  decoder = register_module("decoder", torch::nn::Linear(o.hidden_size(), o.out_size()));
  drop = register_module("drop", torch::nn::Dropout(o.emb_dropout()));
  torch::NoGradGuard ng;
  decoder->bias.fill_(0);
  decoder->weight.normal_(0, 0.01);
}

torch::Tensor TextEncoderTCNImpl::forward_tcn(const torch::Tensor& text) {
  require(text.dim() == 2, "text", "word indices must be (B, T), got " + shape_str(text.sizes().vec()));
  require(text.scalar_type() == torch::kInt64, "text", "word indices must be int64");
  if (text.numel() > 0) {
    auto mm = torch::aminmax(text);
    const int64_t lo = std::get<0>(mm).item<int64_t>(), hi = std::get<1>(mm).item<int64_t>();
    require(lo >= 0 && hi < options.n_words(), "text",
            "word index " + std::to_string(lo < 0 ? lo : hi) + " outside the vocabulary [0, " +
                std::to_string(options.n_words()) + ")");
  }
  auto y = drop(embedding(text)).transpose(1, 2);
  for (const auto& m : *network) y = m->as<TemporalBlockImpl>()->forward(y);
  return y;
}

torch::Tensor TextEncoderTCNImpl::forward(const torch::Tensor& text) {
  return decoder(forward_tcn(text).transpose(1, 2)).contiguous();
}

// ---------------------------------------------------------------------------------------------------------
// Generator level

PoseGeneratorImpl::PoseGeneratorImpl(const PoseGeneratorOptions& o) : options(o) {
  const auto& ctx = o.input_context();
  require(ctx == "both" || ctx == "audio" || ctx == "text" || ctx == "none", "generator",
          "input_context must be both | audio | text | none, got '" + ctx + "'");
  require(o.z_type() == "speaker" || o.z_type() == "random" || o.z_type() == "none", "generator",
          "z_type must be speaker | random | none, got '" + o.z_type() + "'");
  in_size = o.pose_dim() + 1;
  if (ctx == "both") in_size += 2 * o.feat_size();
  else if (ctx != "none") in_size += o.feat_size();
  // Published: the text encoder exists whatever the context (and its output is ignored for 'audio').
  text_encoder = register_module(
      "text_encoder", TextEncoderTCN(TextEncoderTCNOptions(o.n_words(), o.hidden_size(), o.n_layers())
                                         .embed_size(o.word_embed_size())
                                         .dropout(o.dropout())
                                         .out_size(o.feat_size())));
  if (o.z_type() != "none") {
    in_size += o.z_size();
    if (o.z_type() == "speaker") {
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
                                           const torch::Tensor& eps) {
  const auto& o = options;
  require(pre_seq.defined() && pre_seq.dim() == 3 && pre_seq.size(2) == o.pose_dim() + 1, "pre_seq",
          "expected (B, T, " + std::to_string(o.pose_dim() + 1) + "), got " +
              (pre_seq.defined() ? shape_str(pre_seq.sizes().vec()) : std::string("nothing")));
  const int64_t B = pre_seq.size(0), T = pre_seq.size(1);
  const auto& ctx = o.input_context();
  GeneratorOutput r;
  std::vector<torch::Tensor> parts{pre_seq};
  if (ctx == "both" || ctx == "audio") {
    require(audio.defined() && audio.dim() == 3 && audio.size(0) == B && audio.size(1) == T &&
                audio.size(2) == o.feat_size(),
            "audio feature", "expected (" + std::to_string(B) + ", " + std::to_string(T) + ", " +
                                 std::to_string(o.feat_size()) + "), got " +
                                 (audio.defined() ? shape_str(audio.sizes().vec()) : std::string("nothing")));
    parts.push_back(audio);
  }
  if (ctx == "both" || ctx == "text") {
    require(text.defined() && text.dim() == 2 && text.size(0) == B && text.size(1) == T, "text",
            "expected (" + std::to_string(B) + ", " + std::to_string(T) + ") word indices, got " +
                (text.defined() ? shape_str(text.sizes().vec()) : std::string("nothing")));
    r.text_feat = text_encoder(text);
    parts.push_back(r.text_feat);
  }
  if (o.z_type() != "none") {
    if (eps.defined())
      require(eps.dim() == 2 && eps.size(0) == B && eps.size(1) == o.z_size(), "eps",
              "expected (" + std::to_string(B) + ", " + std::to_string(o.z_size()) + "), got " +
                  shape_str(eps.sizes().vec()));
    if (o.z_type() == "speaker") {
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
