// Text encoder: word embedding and the causal weight-normed temporal convolution network.
#include "model/text_encoder.h"

#include <cmath>

#include "common/error.h"

namespace ha2g {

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

}  // namespace ha2g
