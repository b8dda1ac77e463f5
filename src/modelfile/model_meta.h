// The metadata half of our model files (format, version, config JSON, vocabularies, statistics, training
// info): read and validated without building a model, so it can be checked — and fuzzed — on its own.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "io/safetensors.h"
#include "model/config.h"

namespace ha2g {

inline constexpr const char* kModelFileFormat = "ha2g-model";
inline constexpr int kModelFileVersion = 1;
inline constexpr const char* kFgdNetFileFormat = "ha2g-fgd-net";

struct ModelFileInfo {
  std::string hint;                   // free text shown to users (e.g. "TED-Expressive, trained by ...")
  std::vector<std::string> words;     // word vocabulary by index (PAD, SOS, EOS, UNK, ...); may be empty
  std::vector<std::string> speakers;  // speaker vocabulary by index (row 0 unused); may be empty
  std::vector<double> mean_dir_vec;   // stored only when different from the skeleton's table
  std::vector<double> mean_pose;      // likewise
  nlohmann::json training = nlohmann::json::object();  // epoch, FGD, dataset, command line...
};

struct ModelFileMeta {
  ModelConfig config;
  ModelFileInfo info;
  bool has_discriminator = false;
};

// Format and version of `tf`; Error naming `path` unless it is a `format` file this build reads.
void check_file_format(const TensorFile& tf, const std::string& path, const char* format);
// Metadata `key` parsed as JSON (null when absent and not `required`); Error naming `path` otherwise.
nlohmann::json model_meta_json(const TensorFile& tf, const std::string& key, const std::string& path, bool required);
// Everything a model file says besides its tensors, checked for consistency (config, vocabulary sizes,
// statistics lengths). Error naming `path`.
ModelFileMeta parse_model_file_meta(const TensorFile& tf, const std::string& path);

}  // namespace ha2g
