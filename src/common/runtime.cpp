// Device parsing and thread setup (see runtime.h).
#include "common/runtime.h"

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

void use_all_cores(int n) {
  if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(n);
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
