// How big a HA2G model a config describes, computed from the config alone — so a config from a stranger's
// file (model-file metadata, a checkpoint's args, a YAML) is refused before gigabytes are allocated for it.
#pragma once
#include <cstdint>
#include <string>

#include "model/config.h"

namespace ha2g {

// Upper bound on the parameter and buffer values of HA2GModel(cfg): exact for every part that grows with
// the config (embeddings, GRUs, TCNs, heads), plus a fixed allowance (kModelFixedAllowance) for the
// fixed-size parts (ResNet audio/identity encoders, discriminator). Saturates instead of overflowing.
uint64_t model_value_bound(const ModelConfig& cfg);

inline constexpr uint64_t kModelFixedAllowance = uint64_t(48) << 20;  // values
inline constexpr uint64_t kMaxModelValues = uint64_t(1) << 31;         // 8 GiB of float32

// Error naming `where` when the model would exceed kMaxModelValues, or — when `file_values` is given
// (≥ 0) — when it needs more values than the file's tensors hold (plus the fixed allowance): a file
// cannot fill a model larger than itself.
void check_model_size(const ModelConfig& cfg, const std::string& where, int64_t file_values = -1);

}  // namespace ha2g
