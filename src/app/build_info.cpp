// The build report (see build_info.h). The BLAS is found by asking the loaded libraries, since Debian
// switches libblas.so.3 between implementations without relinking (reference BLAS is ~4x slower).
#include "app/build_info.h"

#include <dlfcn.h>
#include <link.h>
#include <sndfile.h>
#include <soxr.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <climits>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "ha2g/version.h"
#include "media/container.h"

extern "C" {
#include <libavcodec/avcodec.h>
}

namespace ha2g {
namespace {

// The value of "key" in at::show_config()'s lines ("  - CPU capability usage: AVX2", "BLAS_INFO=open, ").
std::string config_value(const std::string& config, const std::string& key) {
  size_t p = config.find(key);
  if (p == std::string::npos) return "";
  p += key.size();
  size_t e = config.find_first_of(",\n", p);
  std::string v = config.substr(p, e == std::string::npos ? std::string::npos : e - p);
  while (!v.empty() && (v.front() == ' ' || v.front() == ':' || v.front() == '=')) v.erase(v.begin());
  while (!v.empty() && v.back() == ' ') v.pop_back();
  return v;
}

int collect_blas(dl_phdr_info* info, size_t, void* data) {
  const std::string name = info->dlpi_name ? info->dlpi_name : "";
  if (name.find("blas") != std::string::npos || name.find("mkl") != std::string::npos ||
      name.find("blis") != std::string::npos) {
    std::error_code ec;
    const std::string real = std::filesystem::canonical(name, ec).string();
    auto* out = static_cast<std::string*>(data);
    if (!out->empty()) *out += ", ";
    *out += ec || real == name ? name : name + " -> " + real;
  }
  return 0;
}

std::string blas_line(const std::string& config) {
  std::string s;
  using ConfigFn = const char* (*)();
  using ThreadsFn = int (*)();
  if (auto f = reinterpret_cast<ConfigFn>(dlsym(RTLD_DEFAULT, "openblas_get_config"))) {
    s = std::string("OpenBLAS (") + f() + ")";
    if (auto t = reinterpret_cast<ThreadsFn>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads")))
      s += ", " + std::to_string(t()) + " threads";
  } else if (dlsym(RTLD_DEFAULT, "bli_info_get_version_str")) {
    s = "BLIS";
  } else if (dlsym(RTLD_DEFAULT, "MKL_Get_Version_String")) {
    s = "Intel MKL";
  } else {
    s = "reference BLAS or unknown (slow: install libopenblas0-pthread)";
  }
  std::string libs;
  dl_iterate_phdr(collect_blas, &libs);
  if (!libs.empty()) s += "; loaded: " + libs;
  const std::string built = config_value(config, "BLAS_INFO");
  if (!built.empty()) s += "; LibTorch built for: " + built;
  return s;
}

std::string cpu_line(const std::string& config) {
  std::string model;
  std::ifstream in("/proc/cpuinfo");
  for (std::string l; std::getline(in, l);)
    if (l.rfind("model name", 0) == 0) {
      model = l.substr(l.find(':') + 2);
      break;
    }
  if (model.empty()) model = "unknown CPU";
  std::string s = model + ", " + std::to_string(std::thread::hardware_concurrency()) + " logical cores; has";
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  struct {
    const char* name;
    bool on;
  } f[] = {{"sse4.2", __builtin_cpu_supports("sse4.2") != 0}, {"avx", __builtin_cpu_supports("avx") != 0},
           {"avx2", __builtin_cpu_supports("avx2") != 0},     {"fma", __builtin_cpu_supports("fma") != 0},
           {"avx512f", __builtin_cpu_supports("avx512f") != 0}, {"avx512bw", __builtin_cpu_supports("avx512bw") != 0},
           {"avx512vl", __builtin_cpu_supports("avx512vl") != 0}};
  for (const auto& x : f)
    if (x.on) s += std::string(" ") + x.name;
#else
  s += " (feature list only on x86)";
#endif
  const std::string cap = config_value(config, "CPU capability usage");
  s += "; LibTorch kernels: " + (cap.empty() ? std::string("?") : cap);
  if (const char* env = std::getenv("ATEN_CPU_CAPABILITY")) s += std::string(" (ATEN_CPU_CAPABILITY=") + env + ")";
  return s;
}

}  // namespace

std::string build_info() {
  const std::string config = at::show_config();
  std::ostringstream o;
  o << "ha2g " << HA2G_VERSION << "\n";
  o << "LibTorch " << TORCH_VERSION_MAJOR << "." << TORCH_VERSION_MINOR << "." << TORCH_VERSION_PATCH;
  if (torch::cuda::is_available())
    o << ", CUDA available (" << torch::cuda::device_count() << " device(s))";
  else
    o << ", CPU only (no CUDA device or CUDA not built in)";
  o << "; " << at::get_num_threads() << " intra-op threads\n";
  o << "BLAS: " << blas_line(config) << "\n";
  o << "CPU: " << cpu_line(config) << "\n";
  o << "Media: " << media::ffmpeg_versions() << "; H.264 encoder (libx264): "
    << (avcodec_find_encoder_by_name("libx264") ? "yes" : "no (MPEG-4 part 2 instead)") << "; " << sf_version_string()
    << "; soxr " << soxr_version();
  return o.str();
}

}  // namespace ha2g
