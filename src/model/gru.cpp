// GRU runner: LibTorch's stock module or the fast inference path (all frames' input projections in one
// matmul, the recurrence with the gates fused).
#include "model/gru.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace ha2g {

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

}  // namespace ha2g
