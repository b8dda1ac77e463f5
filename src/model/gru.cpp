// GRU runner: LibTorch's stock module or the fast inference engine (see gru.h, gru_kernels.h).
#include "model/gru.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cstring>

#include "common/error.h"
#include "model/gru_kernels.h"

namespace ha2g {

torch::Tensor sum_directions(const torch::Tensor& out, int64_t hidden) {
  return out.slice(2, 0, hidden) + out.slice(2, hidden, 2 * hidden);
}

namespace {

struct LayerWeights {
  torch::Tensor w_ih, w_hh, b_ih, b_hh;
};

LayerWeights layer_weights(torch::nn::GRU& gru, int64_t layer, int dir) {
  const std::string sfx = "_l" + std::to_string(layer) + (dir ? "_reverse" : "");
  auto get = [&](const std::string& n) {
    auto* t = gru->named_parameters(false).find(n + sfx);
    require(t != nullptr, "gru", "missing parameter " + n + sfx);
    return t->contiguous();
  };
  return {get("weight_ih"), get("weight_hh"), get("bias_ih"), get("bias_hh")};
}

// CPU float32: one direction of one layer for batch rows [b0, b1), with the kernels. x (B, T, in) and
// out (B, T, dirs·H) are contiguous.
void direction_cpu(const kernels::GruKernels& k, const float* x, int64_t in, int64_t T, const LayerWeights& w,
                   bool reverse, int64_t b0, int64_t b1, float* out, int64_t out_w,
                   int64_t off) {
  const int64_t H = w.w_hh.size(1), G = 3 * H, nb = b1 - b0, R = nb * T;
  const int64_t pad = k.pad, Hp = (H + pad - 1) / pad * pad;
  // Every buffer of the time loop is allocated here, once per layer and direction.
  std::vector<float> gi(size_t(R * G + pad)), gh(size_t(nb * G + pad)), h(size_t(nb * Hp)), hn(size_t(nb * Hp));
  k.linear(x + b0 * T * in, in, R, w.w_ih.data_ptr<float>(), in, G, in, w.b_ih.data_ptr<float>(), false, gi.data(), G);
  const float* whh = w.w_hh.data_ptr<float>();
  const float* bhh = w.b_hh.data_ptr<float>();
  float* hp = h.data();
  float* hnp = hn.data();
  for (int64_t s = 0; s < T; ++s) {
    const int64_t t = reverse ? T - 1 - s : s;
    k.linear(hp, Hp, nb, whh, H, G, H, bhh, false, gh.data(), G);
    for (int64_t b = 0; b < nb; ++b) {
      k.gates(gi.data() + (b * T + t) * G, gh.data() + b * G, hp + b * Hp, hnp + b * Hp, H);
      std::memcpy(out + ((b0 + b) * T + t) * out_w + off, hnp + b * Hp, size_t(H) * sizeof(float));
    }
    std::swap(hp, hnp);
  }
}

// Other devices and dtypes: the same recurrence in tensor ops. gi (B, T, 3H) includes b_ih.
void direction_tensor(const torch::Tensor& gi, const LayerWeights& w, bool reverse, torch::Tensor& out, int64_t off) {
  const int64_t B = gi.size(0), T = gi.size(1), H = w.w_hh.size(1);
  auto h = torch::zeros({B, H}, gi.options());
  const auto w_t = w.w_hh.t();
  for (int64_t s = 0; s < T; ++s) {
    const int64_t t = reverse ? T - 1 - s : s;
    auto gh = torch::addmm(w.b_hh, h, w_t).chunk(3, 1);
    auto xc = gi.select(1, t).chunk(3, 1);
    auto r = torch::sigmoid(xc[0] + gh[0]);
    auto z = torch::sigmoid(xc[1] + gh[1]);
    auto n = torch::tanh(xc[2] + r * gh[2]);
    h = (h - n) * z + n;
    out.select(1, t).slice(1, off, off + H).copy_(h);
  }
}

}  // namespace

torch::Tensor fast_gru_forward(torch::nn::GRU& gru, const torch::Tensor& x_in) {
  const auto& o = gru->options;
  require(o.batch_first(), "gru", "the fast GRU path needs batch_first");
  require(o.bias(), "gru", "the fast GRU path needs biases");
  const int dirs = o.bidirectional() ? 2 : 1;
  require(x_in.dim() == 3 && x_in.size(2) == o.input_size(), "gru",
          "input " + shape_str(x_in.sizes().vec()) + " does not match input size " + std::to_string(o.input_size()));
  const int64_t H = o.hidden_size(), L = o.num_layers();
  const int64_t B = x_in.size(0), T = x_in.size(1);
  torch::Tensor x = x_in.contiguous();
  const bool cpu = x.device().is_cpu() && x.scalar_type() == torch::kFloat32;
  for (int64_t l = 0; l < L; ++l) {
    std::vector<LayerWeights> w;
    for (int d = 0; d < dirs; ++d) w.push_back(layer_weights(gru, l, d));
    const int64_t in = x.size(2);
    auto out = torch::empty({B, T, dirs * H}, x.options());
    if (cpu && B * T > 0) {
      const kernels::GruKernels& k = kernels::gru_kernels();
      // Tasks: each direction (on its own thread: they are independent), and for large batches also
      // halves of the batch, so two cores stay busy on a unidirectional GRU too.
      const int threads = at::get_num_threads();
      const int64_t splits = std::clamp<int64_t>(threads / dirs, 1, std::max<int64_t>(1, B / 4));
      const float* xp = x.data_ptr<float>();
      float* op = out.data_ptr<float>();
      at::parallel_for(0, dirs * splits, 1, [&](int64_t t0, int64_t t1) {
        for (int64_t task = t0; task < t1; ++task) {
          const int d = int(task % dirs);
          const int64_t part = task / dirs;
          const int64_t b0 = B * part / splits, b1 = B * (part + 1) / splits;
          if (b1 > b0)
            direction_cpu(k, xp, in, T, w[size_t(d)], d == 1, b0, b1, op, dirs * H, d * H);
        }
      });
    } else {
      const auto flat = x.reshape({B * T, in});
      for (int d = 0; d < dirs; ++d) {
        const torch::Tensor gi = torch::addmm(w[size_t(d)].b_ih, flat, w[size_t(d)].w_ih.t());
        direction_tensor(gi.view({B, T, 3 * H}), w[size_t(d)], d == 1, out, d * H);
      }
    }
    x = out;
  }
  return x;
}

bool fast_gru_directions_in_parallel() {
#ifdef _OPENMP
  return true;
#else
  return false;
#endif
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

}  // namespace ha2g
