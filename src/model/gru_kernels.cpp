// Run-time choice of the fast GRU kernels (gru_kernels.h).
#include "model/gru_kernels.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ha2g::kernels {
namespace portable { extern const GruKernels kKernels; }
#if defined(HA2G_KERNELS_X86)
namespace avx2 { extern const GruKernels kKernels; }
namespace avx512 { extern const GruKernels kKernels; }
#endif

namespace {

bool cpu_has(Isa isa) {
#if defined(HA2G_KERNELS_X86)
  __builtin_cpu_init();
  if (isa == Isa::Avx512) return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma");
  if (isa == Isa::Avx2) return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
  return isa == Isa::Portable;
}

Isa best_isa() {
  for (Isa i : {Isa::Avx512, Isa::Avx2})
    if (cpu_has(i)) return i;
  return Isa::Portable;
}

Isa initial_isa() {
  const Isa best = best_isa();
  const char* env = std::getenv("HA2G_CPU_KERNELS");
  if (!env || !*env) return best;
  Isa want;
  if (!std::strcmp(env, "portable")) want = Isa::Portable;
  else if (!std::strcmp(env, "avx2")) want = Isa::Avx2;
  else if (!std::strcmp(env, "avx512")) want = Isa::Avx512;
  else {
    std::fprintf(stderr, "warning: HA2G_CPU_KERNELS=%s is not portable|avx2|avx512; using the CPU's best\n", env);
    return best;
  }
  if (!cpu_has(want)) {
    std::fprintf(stderr, "warning: HA2G_CPU_KERNELS=%s: this CPU lacks it; using the CPU's best\n", env);
    return best;
  }
  return want;
}

std::atomic<int>& current() {
  static std::atomic<int> isa{int(initial_isa())};
  return isa;
}

}  // namespace

const GruKernels* gru_kernels_for(Isa isa) {
  if (!cpu_has(isa)) return nullptr;
  switch (isa) {
#if defined(HA2G_KERNELS_X86)
    case Isa::Avx512: return &avx512::kKernels;
    case Isa::Avx2: return &avx2::kKernels;
#endif
    default: return &portable::kKernels;
  }
}

const GruKernels& gru_kernels() { return *gru_kernels_for(Isa(current().load(std::memory_order_relaxed))); }

bool set_gru_kernels(Isa isa) {
  if (!cpu_has(isa)) return false;
  current().store(int(isa));
  return true;
}

Isa gru_kernels_isa() { return Isa(current().load()); }

}  // namespace ha2g::kernels
