// Process-wide runtime setup: device parsing and CPU thread count.
#pragma once
#include <torch/torch.h>

#include <string>

namespace ha2g {

// "cpu", "cuda", "cuda:N" → torch::Device; Error when CUDA is asked for but unavailable.
torch::Device parse_device(const std::string& name);

// Uses every core for intra-op parallelism (or `n` threads when n > 0).
void use_all_cores(int n = 0);

}  // namespace ha2g
