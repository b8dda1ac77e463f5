// Model size from a config (see model_size.h). Mirrors the module structure of model/*.cpp.
#include "model/model_size.h"

#include <algorithm>
#include <cstdio>

#include "common/error.h"

namespace ha2g {
namespace {

// Saturating arithmetic: a hostile config must not overflow the bound into something small.
uint64_t add(uint64_t a, uint64_t b) { return a > UINT64_MAX - b ? UINT64_MAX : a + b; }
uint64_t mul(uint64_t a, uint64_t b) { return (a != 0 && b > UINT64_MAX / a) ? UINT64_MAX : a * b; }
uint64_t u(int64_t v) { return v < 0 ? 0 : uint64_t(v); }

// TextEncoderTCN: embedding, n_layers weight-norm temporal blocks (kernel 2, v + g + bias per conv,
// a 1x1 downsample where the width changes), decoder.
uint64_t text_encoder(const ModelConfig& c) {
  const uint64_t h = u(c.hidden_size), k = 2;
  uint64_t n = mul(u(c.n_words), u(c.wordembed_dim));
  uint64_t in = u(c.wordembed_dim);
  for (int64_t i = 0; i < c.n_layers; ++i) {
    n = add(n, add(mul(mul(in, h), k), 2 * h));      // conv1: v, g, bias
    n = add(n, add(mul(mul(h, h), k), 2 * h));       // conv2
    if (in != h) n = add(n, add(mul(in, h), h));     // downsample
    in = h;
  }
  return add(n, add(mul(h, u(c.feat_size)), u(c.feat_size)));
}

// Bidirectional multi-layer GRU (two directions, three gates, input and hidden weights and biases).
uint64_t gru(uint64_t in, uint64_t h, int64_t layers) {
  uint64_t n = 0;
  for (int64_t l = 0; l < layers; ++l) {
    const uint64_t x = l == 0 ? in : 2 * h;
    n = add(n, mul(2 * 3, add(add(mul(x, h), mul(h, h)), 2 * h)));
  }
  return n;
}

}  // namespace

uint64_t model_value_bound(const ModelConfig& c) {
  const uint64_t h = u(c.hidden_size), z = u(c.z_size), f = u(c.feat_size), se = u(c.speaker_embed_size);
  const uint64_t spk = std::max<uint64_t>(u(c.n_speakers), 1);
  uint64_t n = text_encoder(c);  // the shared text encoder
  for (int64_t d : config_level_dims(c)) {
    const uint64_t dim = u(d);
    uint64_t g = text_encoder(c);
    const uint64_t in = dim + 1 + 2 * f + z;  // the largest input any context/z_type gives
    g = add(g, add(mul(spk, se), add(mul(se, z) + z, 2 * (z * z + z))));  // speaker VAE
    g = add(g, gru(in, h, c.n_layers));
    g = add(g, add(add(mul(h, h / 2), h / 2), add(mul(h / 2, dim), dim)));  // MLP head
    n = add(n, g);
  }
  n = add(n, add(mul(spk, se), se * se + se));  // the audio encoder's style-coordinator embedding
  return add(n, kModelFixedAllowance);
}

void check_model_size(const ModelConfig& cfg, const std::string& where, int64_t file_values) {
  const uint64_t n = model_value_bound(cfg);
  auto gib = [](uint64_t v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", double(v) * 4.0 / double(uint64_t(1) << 30));
    return std::string(b);
  };
  if (n > kMaxModelValues)
    fail(where, "the config describes a model of up to " + std::to_string(n) + " values (" + gib(n) +
                    " GiB as float32; n_words " + std::to_string(cfg.n_words) + ", wordembed_dim " +
                    std::to_string(cfg.wordembed_dim) + ", hidden_size " + std::to_string(cfg.hidden_size) +
                    ", n_layers " + std::to_string(cfg.n_layers) + "), more than the limit of " +
                    std::to_string(kMaxModelValues));
  if (file_values >= 0 && n > add(u(file_values), kModelFixedAllowance))
    fail(where, "the config describes a model of up to " + std::to_string(n) + " values but the file holds only " +
                    std::to_string(file_values) + ": config and tensors do not belong together");
}

}  // namespace ha2g
