// State dicts of our modules (published names) and a STRICT loader that reports every missing, unexpected
// or mis-shaped tensor by name and rejects non-finite weights.
#pragma once
#include <functional>
#include <torch/torch.h>

#include <map>
#include <string>

namespace ha2g {

using StateDict = std::map<std::string, torch::Tensor>;

// Parameters and buffers (BatchNorm running stats and num_batches_tracked), detached, with `prefix`.
StateDict state_dict(const torch::nn::Module& m, const std::string& prefix = "");

struct LoadOptions {
  bool allow_missing = false;     // keep the module's current values for absent tensors
  bool allow_unexpected = false;  // ignore tensors the module does not have
  bool check_finite = true;       // NaN / Inf in a floating tensor → Error naming it
  // Called with each source tensor once it has been read (finite check) and once copied: a mapped file's
  // loader gives its pages back there (TensorFile::release), so the file is never resident beside the model.
  std::function<void(const torch::Tensor&)> release;
};

// Copies `sd` (names relative to `m`) into `m` under NoGrad, converting dtype (e.g. float16 files into
// float32 parameters) and device. All problems are collected and reported at once in one Error whose
// `where` is `source`: "missing tensors: a [2, 3], ...; unexpected tensors: ...; shape mismatch: x got
// [..] expected [..]; non-finite values: y". Nothing is modified when any problem is found.
void load_state_dict(torch::nn::Module& m, const StateDict& sd, const std::string& source, const LoadOptions& opt = {});

// Entries whose name starts with `prefix`, with the prefix removed.
StateDict strip_prefix(const StateDict& sd, const std::string& prefix);
StateDict add_prefix(const StateDict& sd, const std::string& prefix);

}  // namespace ha2g
