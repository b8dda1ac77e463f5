// ModelConfig: every hyper-parameter of a HA2G run (the published YAML keys plus ours), one field list
// driving YAML parsing, printing, JSON (stored in model files) and the `--help` text of a config.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace ha2g {

struct Skeleton;

// Mode keys of the config, parsed once from their published strings (the YAML/JSON spelling is the name
// in the tables below) so that forward passes compare enums, never strings.
enum class ZType { kSpeaker, kRandom, kNone };                 // z_type: speaker | random | none
enum class InputContext { kBoth, kAudio, kText, kNone };       // input_context: both | audio | text | none
enum class AudioLevels { kAll, kHigh, kMid, kLow };            // audio_levels: all | high | mid | low
enum class IdentityInput { kSpeaker, kFrames };                // identity: speaker | frames
// model: the network (HA2G or one of the paper's baselines, docs/baselines.md); `trimodal` is accepted for
// multimodal_context (the published name of the Trimodal baseline).
enum class ModelKind { kHierarchy, kSeq2Seq, kSpeech2Gesture, kJointEmbedding, kMultimodalContext };
// The FGD feature network: the dataset's published one, or explicitly one of the two.
enum class FgdNet { kAuto, kMotionAE, kEmbeddingNet };  // net: auto | motion_ae | embedding_net
// How the contrastive logits are formed from the distance d = ‖t_i − a_j‖ of L2-normalised rows.
enum class ContrastiveLogits {
  kDataset,         // the published choice of the dataset: TED Gesture clamped, TED-Expressive plain
  kInverse,         // TED-Expressive: 1/d, no epsilon, no clamp (published train_expressive)
  kInverseClamped,  // TED Gesture: clamp(1/(d + 1e-8), min 1e-8) (published train)
};

template <class E>
struct EnumName {
  E value;
  const char* name;
};
inline constexpr EnumName<ZType> kZTypeNames[] = {
    {ZType::kSpeaker, "speaker"}, {ZType::kRandom, "random"}, {ZType::kNone, "none"}};
inline constexpr EnumName<InputContext> kInputContextNames[] = {
    {InputContext::kBoth, "both"}, {InputContext::kAudio, "audio"}, {InputContext::kText, "text"}, {InputContext::kNone, "none"}};
inline constexpr EnumName<AudioLevels> kAudioLevelsNames[] = {
    {AudioLevels::kAll, "all"}, {AudioLevels::kHigh, "high"}, {AudioLevels::kMid, "mid"}, {AudioLevels::kLow, "low"}};
inline constexpr EnumName<IdentityInput> kIdentityNames[] = {{IdentityInput::kSpeaker, "speaker"},
                                                              {IdentityInput::kFrames, "frames"}};
inline constexpr EnumName<ContrastiveLogits> kContrastiveLogitsNames[] = {{ContrastiveLogits::kDataset, "dataset"},
                                                                          {ContrastiveLogits::kInverse, "inverse"},
                                                                          {ContrastiveLogits::kInverseClamped, "inverse_clamped"}};
inline constexpr EnumName<ModelKind> kModelKindNames[] = {{ModelKind::kHierarchy, "hierarchy"},
                                                          {ModelKind::kSeq2Seq, "seq2seq"},
                                                          {ModelKind::kSpeech2Gesture, "speech2gesture"},
                                                          {ModelKind::kJointEmbedding, "joint_embedding"},
                                                          {ModelKind::kMultimodalContext, "multimodal_context"},
                                                          {ModelKind::kMultimodalContext, "trimodal"}};
inline constexpr EnumName<FgdNet> kFgdNetNames[] = {
    {FgdNet::kAuto, "auto"}, {FgdNet::kMotionAE, "motion_ae"}, {FgdNet::kEmbeddingNet, "embedding_net"}};
// The table of an enum type (overloads used by the generic config code).
inline const auto& enum_names(ZType) { return kZTypeNames; }
inline const auto& enum_names(InputContext) { return kInputContextNames; }
inline const auto& enum_names(AudioLevels) { return kAudioLevelsNames; }
inline const auto& enum_names(IdentityInput) { return kIdentityNames; }
inline const auto& enum_names(ContrastiveLogits) { return kContrastiveLogitsNames; }
inline const auto& enum_names(ModelKind) { return kModelKindNames; }
inline const auto& enum_names(FgdNet) { return kFgdNetNames; }
template <class E>
const char* enum_name(E v) {
  for (const auto& e : enum_names(v))
    if (e.value == v) return e.name;
  return "?";
}
// "a | b | c" for messages and help.
template <class E>
std::string enum_choices() {
  std::string s;
  for (const auto& e : enum_names(E{})) s += std::string(s.empty() ? "" : " | ") + e.name;
  return s;
}
// false when `name` is none of E's names.
template <class E>
bool enum_from_name(const std::string& name, E& out) {
  for (const auto& e : enum_names(E{}))
    if (name == e.name) {
      out = e.value;
      return true;
    }
  return false;
}

// The switches for the published quirks (DESIGN §12): the fields of quirks.def.
struct ModelQuirks {
#define X(name, def, help) bool name = def;
#include "model/quirks.def"
#undef X
};

// Every hyper-parameter of a HA2G run: the fields of model_config.def, plus the quirks.
struct ModelConfig {
#define X(type, name, def, help) type name = def;
#include "model/model_config.def"
#undef X
  ModelQuirks quirks;  // YAML/JSON key "quirks" (a map)
};

// Settings of the FGD feature network and its training (`ha2g train-ae`): the fields of ae_config.def.
struct AeConfig {
#define X(type, name, def, help) type name = def;
#include "model/ae_config.def"
#undef X
};

// Field visitor of every config type (C = ModelConfig or AeConfig, const or not): v(name, field&, help)
// for every field, ModelConfig's quirks as "quirks.<name>". The generic YAML/JSON/help code below works
// through it.
template <class C, class V>
void visit_fields(C& cfg, V&& v) {
  using T = std::remove_const_t<C>;
  static_assert(std::is_same_v<T, ModelConfig> || std::is_same_v<T, AeConfig>, "not a config type");
  if constexpr (std::is_same_v<T, ModelConfig>) {
#define X(type, name, def, help) v(#name, cfg.name, help);
#include "model/model_config.def"
#undef X
#define X(name, def, help) v("quirks." #name, cfg.quirks.name, help);
#include "model/quirks.def"
#undef X
  } else {
#define X(type, name, def, help) v(#name, cfg.name, help);
#include "model/ae_config.def"
#undef X
  }
}

// Error naming the offending key when a value is out of range or inconsistent (dataset, sizes, pose_dim
// vs dataset, n_levels vs skeleton...).
void validate_config(const ModelConfig& cfg, const std::string& source = "config");
void validate_config(const AeConfig& cfg, const std::string& source = "config");
// Fills the values a config derives from others: pose_dim (0 → the dataset's) and, for ModelConfig,
// contrastive_logits (dataset → the dataset's published choice). Idempotent.
void resolve_config(ModelConfig& cfg);
void resolve_config(AeConfig& cfg);

// Generic forms, instantiated for ModelConfig and AeConfig. YAML is strict: an unknown key or a wrong type
// is an Error naming the key and the file; keys absent keep the defaults; the result is validated (not
// resolved: pose_dim 0 stays 0 so that a later `dataset` override still works).
template <class C>
C parse_config_yaml(const std::string& yaml_text, const std::string& source);
template <class C>
C load_config_yaml(const std::string& yaml_path);
// "key=value" (e.g. from the CLI: --set hidden_size=64, --set quirks.face_column_shift=false).
template <class C>
void apply_config_override(C& cfg, const std::string& key_eq_value, const std::string& source = "--set");
// YAML text of every field with its help as a comment, re-parseable.
template <class C>
std::string config_yaml(const C& cfg);
// One line per key: name, type, default, help (the `--help` text of a config).
template <class C>
std::string config_fields_help();
// JSON object with every field (dotted groups as nested objects); strict reader.
template <class C>
nlohmann::json config_json(const C& cfg);
template <class C>
C config_from_json_as(const nlohmann::json& j, const std::string& source);

// The ModelConfig names used across the code base.
inline ModelConfig parse_model_config(const std::string& yaml_text, const std::string& source) {
  return parse_config_yaml<ModelConfig>(yaml_text, source);
}
inline ModelConfig load_model_config(const std::string& yaml_path) { return load_config_yaml<ModelConfig>(yaml_path); }
inline std::string config_to_yaml(const ModelConfig& cfg) { return config_yaml(cfg); }
inline std::string config_help() { return config_fields_help<ModelConfig>(); }
inline nlohmann::json config_to_json(const ModelConfig& cfg) { return config_json(cfg); }
inline ModelConfig config_from_json(const nlohmann::json& j, const std::string& source) {
  return config_from_json_as<ModelConfig>(j, source);
}

// Derived values.
const Skeleton& config_skeleton(const ModelConfig& cfg);               // from `dataset`
int64_t config_pose_dim(const ModelConfig& cfg);                       // pose_dim, or the dataset's when 0
ContrastiveLogits config_contrastive_logits(const ModelConfig& cfg);   // resolved (never kDataset)
int num_levels(const ModelConfig& cfg);                                // 1 if holistic, else skeleton levels
std::vector<std::vector<int>> config_level_bones(const ModelConfig& cfg);  // bone lists per level
std::vector<int64_t> config_level_dims(const ModelConfig& cfg);        // 3·bones per level
int64_t generator_input_size(const ModelConfig& cfg, int64_t level_dim);  // GRU input size of a level

}  // namespace ha2g
