// CPU kernels of the fast GRU path (float32, single-threaded each): the row-major dense product of the
// input and recurrent projections and the fused r/z/n gate update, in AVX-512, AVX2/FMA and portable
// builds of one source, chosen at run time for the CPU (or by HA2G_CPU_KERNELS=portable|avx2|avx512).
#pragma once
#include <cstdint>

namespace ha2g::kernels {

enum class Isa { Portable = 0, Avx2 = 1, Avx512 = 2 };

struct GruKernels {
  // y[r][n] = (accumulate ? y[r][n] : 0) + (bias ? bias[n] : 0) + Σ_k x[r][k]·w[n][k]  for r < R, n < N:
  // x is R rows of K floats (row stride ldx), w the row-major weight as torch stores it (row stride ldw;
  // no repacking, so the model's weights are used in place and not duplicated), y has row stride ldy.
  // Few rows (R < 2·pad: the recurrence) sum lane-wise partial dot products; more rows (a layer's input
  // projection) pack x's rows as columns in a per-thread buffer and sum each output in k order.
  void (*linear)(const float* x, int64_t ldx, int64_t R, const float* w, int64_t ldw, int64_t N, int64_t K,
                 const float* bias,
                 bool accumulate, float* y, int64_t ldy);
  // One GRU step for one row in torch's gate layout and arithmetic: gi, gh are (3H) input and recurrent
  // projections with their biases; r = σ(gi_r + gh_r), z = σ(gi_z + gh_z), n = tanh(gi_n + r·gh_n),
  // h' = (h − n)·z + n. Reads up to `pad` floats past the ends of gi, gh and h and writes as many past
  // the end of h_out (the caller's buffers have that slack); those lanes hold no meaning.
  void (*gates)(const float* gi, const float* gh, const float* h, float* h_out, int64_t H);
  int pad;           // lanes of slack the buffers of gates() need (the vector width)
  const char* name;  // "avx512", "avx2", "portable"
};

// The kernels in use: the best the CPU supports, unless HA2G_CPU_KERNELS names another (one that the
// CPU lacks falls back to the best available with a warning on stderr).
const GruKernels& gru_kernels();
// The kernels of one instruction set, or nullptr when this CPU (or this build) does not have them.
const GruKernels* gru_kernels_for(Isa isa);
// Selects the kernels process-wide (tests, benchmarks); false (and no change) when unavailable.
bool set_gru_kernels(Isa isa);
Isa gru_kernels_isa();

}  // namespace ha2g::kernels
