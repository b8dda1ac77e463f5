// Device parsing and thread setup (see runtime.h).
#include "common/runtime.h"

#include <dlfcn.h>
#include <malloc.h>

#include <cstdlib>
#include <filesystem>
#include <thread>

#include "common/error.h"

namespace ha2g {

torch::Device parse_device(const std::string& name) {
  if (name == "cpu") return torch::kCPU;
  if (name.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available())
      fail("--device", "CUDA requested but this LibTorch build or machine has no CUDA device");
    return torch::Device(name);
  }
  fail("--device", "unknown device '" + name + "' (expected cpu, cuda or cuda:N)");
}

namespace {
// LibTorch parallelises with its own OpenMP pool and calls BLAS from inside it. Debian's LibTorch uses
// OpenBLAS (pthreads build), which starts a second pool of one thread per core that spins and yields
// while it waits: the two pools then take turns on the same cores. Measured on 2 cores (bench_generate,
// 60 s, full size): 6.9x real time with OpenBLAS's default, 23.9x with one OpenBLAS thread; one training
// iteration at batch 8 under load: 38 s vs 3 s. So BLAS runs single-threaded in the calling thread, unless
// the user chose otherwise with OPENBLAS_NUM_THREADS. Looked up at run time: no link dependency on a
// particular BLAS, nothing happens with another one (MKL follows at::set_num_threads itself).
void single_threaded_blas() {
  if (std::getenv("OPENBLAS_NUM_THREADS") != nullptr) return;
  using SetThreads = void (*)(int);
  if (auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(1);
}
}  // namespace

void use_all_cores(int n) {
  if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(n);
  single_threaded_blas();
}

void reuse_freed_memory() {
  // Measured on 2 cores: `ha2g evaluate` (default model, 192 windows) 30 -> 55 windows/s at batch 32,
  // 21 -> 55 at batch 64, +80 MB peak RSS at batch 32; a full-size training iteration (batch 8, after the
  // warm-up) 2.65 -> 2.25 s at the same peak RSS. glibc had been unmapping the activations and faulting
  // them in again batch after batch (a quarter of evaluate's time was in the kernel's page-fault path).
  // bench_generate (full size, 60 s, 2 threads), interleaved runs: 12 % faster, peak RSS 487 -> 479 MB.
  mallopt(M_MMAP_MAX, 0);              // every block from the heap (the mmap threshold caps at 32 MB)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);  // and freed heap memory stays for the next batch
}

std::vector<std::string> data_dirs(const std::string& name, const std::string& source_dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> dirs;
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    for (fs::path d : {exe.parent_path() / ".." / name, exe.parent_path() / name,
                       exe.parent_path() / ".." / "share" / "ha2g" / name})
      dirs.push_back(d.lexically_normal().string());
  if (!source_dir.empty()) dirs.push_back(fs::path(source_dir).lexically_normal().string());
  return dirs;
}

}  // namespace ha2g
