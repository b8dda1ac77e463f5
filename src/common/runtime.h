// Process-wide runtime setup: device parsing and CPU thread count.
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

namespace ha2g {

// "cpu", "cuda", "cuda:N" → torch::Device; Error when CUDA is asked for but unavailable.
torch::Device parse_device(const std::string& name);

// Uses every core for intra-op parallelism (or `n` threads when n > 0), with BLAS single-threaded inside
// LibTorch's pool (runtime.cpp says why).
void use_all_cores(int n = 0);

// Keeps freed large blocks in the process for reuse (glibc malloc) instead of returning each to the
// system and faulting it in again on the next batch: for commands that run the same large batches over
// and over (train, train-ae, evaluate, compare) and for generation, whose chunks allocate the same
// activations chunk after chunk (generate, say, serve, study).
void reuse_freed_memory();

// Where files that ship with ha2g (`name` = "models", "web") are looked for, in order: <exe dir>/../<name>,
// <exe dir>/<name>, <exe dir>/../share/ha2g/<name> (an install), then `source_dir` (the source tree's copy)
// when not empty.
std::vector<std::string> data_dirs(const std::string& name, const std::string& source_dir);

}  // namespace ha2g
