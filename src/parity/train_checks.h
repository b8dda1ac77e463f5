// Shared checks of stored training outputs: one optimizer step of a module (gradients as the optimizer saw
// them, parameters after the Adam step under the fixture's adam_gates rule, BatchNorm buffers) and dropout
// switched off as the fixtures' train mode.
#pragma once
#include <torch/torch.h>

#include <map>
#include <string>

#include "parity/parity.h"

namespace ha2g::parity {

// The Adam step rule: elements whose gradient exceeds the gate must match within the tolerance; the others
// (the sign of a tiny gradient can flip between implementations, moving the parameter by up to 2·lr)
// within 2·lr + tolerance. `key` is the full fixture key ("out.<...>.after.<...>").
void check_adam(Report& r, const Fixture& f, const std::string& key, const torch::Tensor& got,
                const torch::Tensor& grad_ref, double gate, double lr);

// Checks "<prefix>grad.<m>.<p>", "<prefix>after.<m>.<p>" and "<prefix>state.<m>.<b>" (prefix e.g. "out.train.")
// against `module` after the step. `grads` = the gradients the optimizer saw when they differ from the
// module's current .grad() (clipped, or accumulated on afterwards), else nullptr. When the fixture stores
// gradients of this module, every parameter without a stored gradient must have had none and keep its w.*
// value. lr: extra_meta.adam_lr[m]; gates: extra_meta.adam_gates.
void check_module_step(const Fixture& f, Report& r, const std::string& prefix, const std::string& m,
                       torch::nn::Module& module, const std::map<std::string, torch::Tensor>* grads = nullptr);

// Every Dropout p → 0 and every GRU's inter-layer dropout → 0 (the fixtures' train mode).
void disable_dropout(torch::nn::Module& m);

}  // namespace ha2g::parity
