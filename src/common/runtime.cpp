// Device parsing and thread setup (see runtime.h).
#include "common/runtime.h"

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

void use_all_cores(int n) {
  if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(n);
}

}  // namespace ha2g
