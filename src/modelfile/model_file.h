// Our model file: the whole HA2GModel as safetensors (names audio.*, g1.*.., text.*, dis.*) with metadata
// (format "ha2g-model", version, hint, config JSON, vocabularies, statistics, quirks, training info);
// and the FGD feature-network file (format "ha2g-fgd-net": metadata "net" motion_ae = TED-Expressive's MotionAE,
// embedding_net = TED Gesture's EmbeddingNet in pose mode). Atomic writes, strict loads.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "baselines/baseline_model.h"
#include "baselines/feature_net.h"
#include "model/config.h"
#include "modelfile/model_meta.h"
#include "model/discriminator.h"
#include "model/motion_ae.h"
#include "model/ha2g_model.h"

namespace ha2g {

struct SaveModelOptions {
  bool float16 = false;  // store floating tensors as F16 (loaded back as float32)
  bool include_discriminator = true;
};

// Atomic write. Metadata "quirks" records config.quirks (the switches the model was trained with).
void save_model_file(const std::string& path, HA2GModel& model, const ModelFileInfo& info,
                     const SaveModelOptions& opt = {});

struct LoadedModel {
  ModelConfig config;
  HA2GModel model{nullptr};  // eval mode, on `device`
  ModelFileInfo info;
  bool has_discriminator = false;
};

// Error (naming the file) for: not a safetensors file, wrong format/version, bad config JSON, vocabulary
// sizes that do not match the tensors, any missing / unexpected / mis-shaped / non-finite tensor.
LoadedModel load_model_file(const std::string& path, torch::Device device = torch::kCPU);
// A baseline (model: seq2seq | speech2gesture | joint_embedding | multimodal_context) in the same format:
// the state dict of BaselineModel ("gen.*", "dis.*"). Each loader refuses the other's kind with an Error.
void save_baseline_file(const std::string& path, BaselineModel& model, const ModelFileInfo& info,
                        const SaveModelOptions& opt = {});
struct LoadedBaseline {
  ModelConfig config;
  BaselineModel model{nullptr};  // eval mode, on `device`
  ModelFileInfo info;
};
LoadedBaseline load_baseline_file(const std::string& path, torch::Device device = torch::kCPU);
// The `model:` kind a model file holds (reads the metadata only).
ModelKind model_file_kind(const std::string& path);
// Only the metadata (cheap: no model is built).
ModelFileInfo read_model_file_info(const std::string& path, ModelConfig* config = nullptr);

// FGD feature network files. Metadata: net (motion_ae | embedding_net; absent = motion_ae, the files written
// before TED Gesture's network existed), pose_dim, latent_dim (motion_ae), linear_leaky_slope, info (JSON).
void save_fgd_net_file(const std::string& path, const FeatureNet& net, const nlohmann::json& info = nlohmann::json::object());
// Either kind, by the file's "net". Error (naming the file) for another format, a bad pose_dim / latent_dim /
// slope, an unknown net, any missing / unexpected / mis-shaped / non-finite tensor.
FeatureNet load_feature_net_file(const std::string& path, torch::Device device = torch::kCPU,
                                 nlohmann::json* info = nullptr);
// A MotionAE file only (Error for an EmbeddingNet one).
MotionAE load_fgd_net_file(const std::string& path, torch::Device device = torch::kCPU, nlohmann::json* info = nullptr);

// Default model location when --model is omitted: $HA2G_MODEL, then <exe dir>/../models/, <exe dir>/models/
// and the source tree's models/ (ha2g_default.safetensors). Error listing the places looked at.
std::string default_model_path();

}  // namespace ha2g
