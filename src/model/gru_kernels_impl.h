// The body of the fast GRU kernels, compiled once per instruction set: the including file defines
// HA2G_KERNEL_NS (its namespace) and HA2G_KERNEL_VL (floats per vector) and builds with that ISA's flags.
// GCC/Clang vector extensions keep it one portable source; nothing here includes torch.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "model/gru_kernels.h"

namespace ha2g::kernels::HA2G_KERNEL_NS {
namespace {

constexpr int VL = HA2G_KERNEL_VL;
typedef float vf __attribute__((vector_size(VL * 4)));
typedef int32_t vi __attribute__((vector_size(VL * 4)));

inline vf loadu(const float* p) {
  vf v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void storeu(float* p, vf v) { std::memcpy(p, &v, sizeof v); }
inline vf splat(float a) { return vf{} + a; }
inline float hsum(vf v) {
  // Halving by lane shuffles: log2(VL) vector adds, the same association on every call.
#if HA2G_KERNEL_VL == 16
  const auto a = __builtin_shufflevector(v, v, 0, 1, 2, 3, 4, 5, 6, 7) +
                 __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15);
#else
  const auto a = v;
#endif
#if HA2G_KERNEL_VL >= 8
  const auto b = __builtin_shufflevector(a, a, 0, 1, 2, 3) + __builtin_shufflevector(a, a, 4, 5, 6, 7);
#else
  const auto b = a;
#endif
  const auto c = __builtin_shufflevector(b, b, 0, 1) + __builtin_shufflevector(b, b, 2, 3);
  return c[0] + c[1];
}

// Lane mask for the last, overlapping vector of a row of K ≥ VL: lanes whose column the main loop
// already covered (index < done) are zeroed.
inline vf tail_mask(int64_t K, int64_t done) {
  vi idx;
  for (int i = 0; i < VL; ++i) idx[i] = int32_t(K - VL + i);
  return (vf)(idx >= int32_t(done));
}
inline vf and_mask(vf x, vf m) { return (vf)((vi)x & (vi)m); }

// RB rows of x against NB rows of w: RB·NB dot products of length K, vectorised over k.
template <int RB, int NB>
inline void tile(const float* x, int64_t ldx, const float* w, int64_t ldw, int64_t K, const float* bias, bool accumulate, float* y,
                 int64_t ldy) {
  vf acc[RB][NB];
  for (int r = 0; r < RB; ++r)
    for (int j = 0; j < NB; ++j) acc[r][j] = vf{};
  int64_t k = 0;
  for (; k + VL <= K; k += VL) {
    vf wv[NB];
    for (int j = 0; j < NB; ++j) wv[j] = loadu(w + j * ldw + k);
    for (int r = 0; r < RB; ++r) {
      const vf xv = loadu(x + r * ldx + k);
      for (int j = 0; j < NB; ++j) acc[r][j] += xv * wv[j];
    }
  }
  if (k < K && K >= VL) {
    // The remainder as one more vector that ends at K, its already-summed lanes masked off in x.
    const vf m = tail_mask(K, k);
    vf wv[NB];
    for (int j = 0; j < NB; ++j) wv[j] = loadu(w + j * ldw + K - VL);
    for (int r = 0; r < RB; ++r) {
      const vf xv = and_mask(loadu(x + r * ldx + K - VL), m);
      for (int j = 0; j < NB; ++j) acc[r][j] += xv * wv[j];
    }
    k = K;
  }
  for (int r = 0; r < RB; ++r)
    for (int j = 0; j < NB; ++j) {
      float s = hsum(acc[r][j]);
      for (int64_t q = k; q < K; ++q) s += x[r * ldx + q] * w[j * ldw + q];
      float* o = y + r * ldy + j;
      float base = accumulate ? *o : 0.f;
      if (bias) base += bias[j];
      *o = base + s;
    }
}

using TileFn = void (*)(const float*, int64_t, const float*, int64_t, int64_t, const float*, bool, float*, int64_t);

template <int RB>
TileFn tile_for(int nb) {
  switch (nb) {
    case 1: return &tile<RB, 1>;
    case 2: return &tile<RB, 2>;
    case 3: return &tile<RB, 3>;
    case 4: return &tile<RB, 4>;
    case 5: return &tile<RB, 5>;
    case 6: return &tile<RB, 6>;
    case 7: return &tile<RB, 7>;
    default: return &tile<RB, 8>;
  }
}
TileFn tile_fn(int rb, int nb) {
  switch (rb) {
    case 1: return tile_for<1>(nb);
    case 2: return tile_for<2>(nb);
    case 3: return tile_for<3>(nb);
    default: return tile_for<4>(nb);
  }
}

// Many rows (a layer's input projection: the 34 frames of a window, or more at batch > 1): y's tile
// as outer products. The rows of x are packed as columns (K × kOpRows, zero past R), and each weight
// value multiplies a whole vector of rows, so no horizontal sums are needed and every weight is read
// once per block of kOpRows rows. Twice the dot-product tiles' rate on AVX-512 (34×600 → 900: 38 →
// ~75 GMAC/s on one core). Each output is the k-ordered sum of its products, then + bias.
constexpr int kOpVecs = 3;                  // vectors of rows per block
constexpr int kOpRows = kOpVecs * VL;       // rows per block
constexpr int kOpNb = VL >= 16 ? 8 : 4;     // weight rows per tile: kOpNb · kOpVecs accumulators

template <int NB>
inline void outer_tile(const float* xT, const float* w, int64_t ldw, int64_t K, float* out) {
  vf acc[NB][kOpVecs];
  for (int j = 0; j < NB; ++j)
    for (int v = 0; v < kOpVecs; ++v) acc[j][v] = vf{};
  for (int64_t k = 0; k < K; ++k) {
    vf xv[kOpVecs];
    for (int v = 0; v < kOpVecs; ++v) xv[v] = loadu(xT + k * kOpRows + v * VL);
    for (int j = 0; j < NB; ++j) {
      const vf s = splat(w[j * ldw + k]);
      for (int v = 0; v < kOpVecs; ++v) acc[j][v] += s * xv[v];
    }
  }
  for (int j = 0; j < NB; ++j)
    for (int v = 0; v < kOpVecs; ++v) storeu(out + j * kOpRows + v * VL, acc[j][v]);
}

using OuterFn = void (*)(const float*, const float*, int64_t, int64_t, float*);
OuterFn outer_fn(int nb) {
  switch (nb) {
    case 1: return &outer_tile<1>;
    case 2: return &outer_tile<2>;
    case 3: return &outer_tile<3>;
#if HA2G_KERNEL_VL >= 16
    case 4: return &outer_tile<4>;
    case 5: return &outer_tile<5>;
    case 6: return &outer_tile<6>;
    case 7: return &outer_tile<7>;
    default: return &outer_tile<8>;
#else
    default: return &outer_tile<4>;
#endif
  }
}

void linear_outer(const float* x, int64_t ldx, int64_t R, const float* w, int64_t ldw, int64_t N, int64_t K,
                  const float* bias, bool accumulate, float* y, int64_t ldy) {
  // One packing buffer per thread (the two GRU directions run on two threads), K · kOpRows floats.
  thread_local std::vector<float> xt;
  if (xt.size() < size_t(K * kOpRows)) xt.resize(size_t(K * kOpRows));
  float tile_out[kOpNb * kOpRows];
  for (int64_t r0 = 0; r0 < R; r0 += kOpRows) {
    const int64_t rows = R - r0 < kOpRows ? R - r0 : kOpRows;
    for (int64_t i = 0; i < kOpRows; ++i) {
      const float* xr = x + (r0 + i) * ldx;
      for (int64_t k = 0; k < K; ++k) xt[size_t(k * kOpRows + i)] = i < rows ? xr[k] : 0.f;
    }
    for (int64_t n0 = 0; n0 < N; n0 += kOpNb) {
      const int nb = int(N - n0 < kOpNb ? N - n0 : kOpNb);
      outer_fn(nb)(xt.data(), w + n0 * ldw, ldw, K, tile_out);
      for (int j = 0; j < nb; ++j) {
        const float b = bias ? bias[n0 + j] : 0.f;
        for (int64_t i = 0; i < rows; ++i) {
          float* o = y + (r0 + i) * ldy + n0 + j;
          *o = ((accumulate ? *o : 0.f) + b) + tile_out[j * kOpRows + i];
        }
      }
    }
  }
}

void linear(const float* x, int64_t ldx, int64_t R, const float* w, int64_t ldw, int64_t N, int64_t K, const float* bias,
            bool accumulate, float* y, int64_t ldy) {
  if (R >= 2 * VL) return linear_outer(x, ldx, R, w, ldw, N, K, bias, accumulate, y, ldy);
  // Few rows (the recurrence at small batch): rows of w outermost, so each weight row is read from memory
  // once per call and the (small) x rows stay in cache. A single row (the batch-1 recurrence) runs 8
  // weight rows at once for enough independent accumulators; several rows share each weight load 4 ways.
  const int rb_max = R >= 4 ? 4 : int(R);
  const int nb_max = R == 1 ? 8 : R < 4 ? 4 : 3;
  for (int64_t n0 = 0; n0 < N; n0 += nb_max) {
    const int nb = int(N - n0 < nb_max ? N - n0 : nb_max);
    const float* wn = w + n0 * ldw;
    const float* bn = bias ? bias + n0 : nullptr;
    for (int64_t r0 = 0; r0 < R; r0 += rb_max) {
      const int rb = int(R - r0 < rb_max ? R - r0 : rb_max);
      tile_fn(rb, nb)(x + r0 * ldx, ldx, wn, ldw, K, bn, accumulate, y + r0 * ldy + n0, ldy);
    }
  }
}

// exp on [-87.3, 88.3] (inputs clamped) by range reduction to r ∈ [−ln2/2, ln2/2] and a degree-6
// polynomial (the classic single-precision minimax coefficients): about 1 ulp.
inline vf vexp(vf x) {
  const vf lo = splat(-87.3f), hi = splat(88.3f);
  x = x < lo ? lo : x;
  x = x > hi ? hi : x;
  const vf magic = splat(12582912.f);  // 1.5·2^23: adding it rounds to an integer held in the low bits
  const vf t = x * 1.44269504088896341f + magic;
  const vf n = t - magic;
  vf r = x - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  vf p = splat(1.9875691500e-4f);
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const vf e = (r * r) * p + r + 1.0f;
  const vi ni = (vi)t - (vi)magic;
  const vi bits = (ni + 127) << 23;
  return e * (vf)bits;
}
inline vf vsigmoid(vf x) { return 1.0f / (1.0f + vexp(-x)); }
inline vf vtanh(vf x) { return 2.0f / (1.0f + vexp(-2.0f * x)) - 1.0f; }

void gates(const float* gi, const float* gh, const float* h, float* h_out, int64_t H) {
  for (int64_t j = 0; j < H; j += VL) {
    const vf r = vsigmoid(loadu(gi + j) + loadu(gh + j));
    const vf z = vsigmoid(loadu(gi + H + j) + loadu(gh + H + j));
    const vf n = vtanh(loadu(gi + 2 * H + j) + r * loadu(gh + 2 * H + j));
    storeu(h_out + j, (loadu(h + j) - n) * z + n);
  }
}

}  // namespace

extern const GruKernels kKernels;
const GruKernels kKernels{&linear, &gates, VL, HA2G_KERNEL_NAME};

}  // namespace ha2g::kernels::HA2G_KERNEL_NS
