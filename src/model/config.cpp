// ModelConfig: YAML / JSON / text forms, all driven by the one field list of config.h.
#include "model/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <type_traits>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/yaml.h"
#include "skeleton/skeleton.h"

namespace ha2g {
namespace {

template <class T>
std::string type_name() {
  if constexpr (std::is_enum_v<T>) return enum_choices<T>();
  else if constexpr (std::is_same_v<T, std::string>) return "string";
  else if constexpr (std::is_same_v<T, bool>) return "bool";
  else if constexpr (std::is_same_v<T, int64_t>) return "int";
  else if constexpr (std::is_same_v<T, double>) return "float";
  else return "list of floats";
}

std::string yaml_mark(const YAML::Node& n) {
  const auto m = n.Mark();
  if (m.line < 0) return "";
  return " (line " + std::to_string(m.line + 1) + ")";
}

// Converts one YAML value into a field; Error names the key and the file.
template <class T>
void set_from_yaml(T& field, const YAML::Node& n, const std::string& key, const std::string& source) {
  const std::string where = source;
  auto bad = [&](const std::string& why) {
    fail(where, "key '" + key + "'" + yaml_mark(n) + ": " + why + " (expected " + type_name<T>() + ")");
  };
  try {
    if constexpr (std::is_same_v<T, std::vector<double>>) {
      field.clear();
      if (n.IsNull()) return;
      if (!n.IsSequence()) bad("not a list");
      // The published configs write mean_pose as a flat list; nested lists (e.g. per joint) are flattened.
      std::function<void(const YAML::Node&)> add = [&](const YAML::Node& e) {
        if (e.IsSequence()) {
          for (const auto& x : e) add(x);
        } else if (e.IsScalar()) {
          double v = e.as<double>();
          if (!std::isfinite(v)) bad("non-finite number");
          field.push_back(v);
        } else {
          bad("list element is not a number");
        }
      };
      add(n);
      if (field.size() > 100000) bad("list too long");
    } else if constexpr (std::is_enum_v<T>) {
      if (!n.IsScalar()) bad("not a scalar");
      if (!enum_from_name(n.as<std::string>(), field)) bad("'" + n.as<std::string>() + "' is not one of them");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (n.IsNull()) {
        field.clear();
        return;
      }
      if (!n.IsScalar()) bad("not a scalar");
      field = n.as<std::string>();
      // Configs are written back as JSON (model files, config.yml), whose writer throws on invalid UTF-8
      // (an uncaught exception found by fuzz_config): refuse it here, naming the key.
      try {
        (void)nlohmann::json(field).dump();
      } catch (const nlohmann::json::exception&) {
        bad("not valid UTF-8 text");
      }
    } else {
      if (!n.IsScalar()) bad("not a scalar");
      if constexpr (std::is_same_v<T, int64_t>) {
        // Accept 1e3-style integers only when exact.
        const std::string s = n.as<std::string>();
        try {
          field = n.as<int64_t>();
        } catch (const YAML::Exception&) {
          double d = n.as<double>();
          if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9e15) bad("'" + s + "' is not an integer");
          field = int64_t(d);
        }
      } else if constexpr (std::is_same_v<T, double>) {
        field = n.as<double>();
        if (!std::isfinite(field)) bad("non-finite number");
      } else {
        field = n.as<bool>();
      }
    }
  } catch (const YAML::Exception& e) {
    bad(std::string("cannot convert '") + (n.IsScalar() ? n.Scalar() : std::string("<node>")) + "'");
  }
}

template <class T>
void set_from_json(T& field, const nlohmann::json& j, const std::string& key, const std::string& source) {
  auto bad = [&](const std::string& why) {
    fail(source, "config key '" + key + "': " + why + " (expected " + type_name<T>() + ")");
  };
  if constexpr (std::is_same_v<T, std::vector<double>>) {
    if (j.is_null()) {
      field.clear();
      return;
    }
    if (!j.is_array()) bad("not a list");
    field.clear();
    for (const auto& e : j) {
      if (!e.is_number()) bad("list element is not a number");
      field.push_back(e.get<double>());
    }
  } else if constexpr (std::is_enum_v<T>) {
    if (!j.is_string() || !enum_from_name(j.get<std::string>(), field)) bad("not one of them");
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!j.is_string()) bad("not a string");
    field = j.get<std::string>();
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) bad("not a boolean");
    field = j.get<bool>();
  } else if constexpr (std::is_same_v<T, int64_t>) {
    if (!j.is_number_integer()) bad("not an integer");
    field = j.get<int64_t>();
  } else {
    if (!j.is_number()) bad("not a number");
    field = j.get<double>();
  }
}

// Calls f(field&) for the field named `key`; false when there is none.
template <class C, class F>
bool with_field(C& cfg, const std::string& key, F&& f) {
  bool found = false;
  visit_fields(cfg, [&](const char* name, auto& field, const char*) {
    if (!found && key == name) {
      found = true;
      f(field);
    }
  });
  return found;
}

// True when some field of C is named "<group>.<x>" (a nested map in YAML/JSON, e.g. quirks).
template <class C>
bool is_group(const std::string& group) {
  C probe;
  bool found = false;
  visit_fields(probe, [&](const char* name, const auto&, const char*) {
    found = found || std::string(name).rfind(group + ".", 0) == 0;
  });
  return found;
}

template <class C>
void apply_yaml_map(C& cfg, const YAML::Node& root, const std::string& source, const std::string& prefix) {
  for (const auto& kv : root) {
    const std::string key = prefix + yaml_key(kv.first, source);
    if (prefix.empty() && is_group<C>(key)) {
      if (kv.second.IsNull()) continue;
      if (!kv.second.IsMap()) fail(source, "key '" + key + "'" + yaml_mark(kv.second) + ": expected a map of switches");
      apply_yaml_map(cfg, kv.second, source, key + ".");
      continue;
    }
    bool ok = with_field(cfg, key, [&](auto& field) { set_from_yaml(field, kv.second, key, source); });
    if (!ok) fail(source, "unknown key '" + key + "'" + yaml_mark(kv.first));
  }
}

template <class T>
nlohmann::json json_value(const T& v) {
  if constexpr (std::is_enum_v<T>) return enum_name(v);
  else return nlohmann::json(v);
}

template <class T>
std::string value_text(const T& v) {
  return json_value(v).dump();
}

}  // namespace

template <class C>
C parse_config_yaml(const std::string& yaml_text, const std::string& source) {
  YAML::Node root = load_yaml_guarded(yaml_text, source);
  C cfg;
  if (!root.IsNull()) {
    if (!root.IsMap()) fail(source, "a config file must be a YAML map of key: value");
    apply_yaml_map(cfg, root, source, "");
  }
  validate_config(cfg, source);
  return cfg;
}

template <class C>
C load_config_yaml(const std::string& yaml_path) {
  return parse_config_yaml<C>(read_file(yaml_path, size_t(16) << 20), yaml_path);
}

template <class C>
void apply_config_override(C& cfg, const std::string& key_eq_value, const std::string& source) {
  auto eq = key_eq_value.find('=');
  if (eq == std::string::npos || eq == 0) fail(source, "expected key=value, got '" + key_eq_value + "'");
  std::string key = key_eq_value.substr(0, eq);
  std::string value = key_eq_value.substr(eq + 1);
  YAML::Node n = load_yaml_guarded(value, source + " (key '" + key + "')");
  bool ok = with_field(cfg, key, [&](auto& field) { set_from_yaml(field, n, key, source); });
  if (!ok) fail(source, "unknown key '" + key + "'");
  validate_config(cfg, source);
}

template <class C>
std::string config_yaml(const C& cfg) {
  std::ostringstream os;
  os << "# ha2g config\n";
  std::string group;
  visit_fields(cfg, [&](const char* name, const auto& field, const char* help) {
    const std::string n = name;
    const auto dot = n.find('.');
    if (dot != std::string::npos) {
      if (n.substr(0, dot) != group) os << n.substr(0, dot) << ":\n";
      group = n.substr(0, dot);
      os << "  " << n.substr(dot + 1) << ": " << value_text(field) << "  # " << help << "\n";
    } else {
      os << n << ": " << value_text(field) << "  # " << help << "\n";
    }
  });
  return os.str();
}

template <class C>
std::string config_fields_help() {
  std::ostringstream os;
  C def;
  os << "Config keys (YAML; unknown keys are errors; dotted keys such as quirks.* go in a map of that name):\n";
  visit_fields(def, [&](const char* name, const auto& field, const char* help) {
    using T = std::decay_t<decltype(field)>;
    os << "  " << name << " (" << type_name<T>() << ", default " << value_text(field) << "): " << help << "\n";
  });
  return os.str();
}

template <class C>
nlohmann::json config_json(const C& cfg) {
  nlohmann::json j = nlohmann::json::object();
  visit_fields(cfg, [&](const char* name, const auto& field, const char*) {
    const std::string n = name;
    const auto dot = n.find('.');
    if (dot != std::string::npos) j[n.substr(0, dot)][n.substr(dot + 1)] = json_value(field);
    else j[n] = json_value(field);
  });
  return j;
}

template <class C>
C config_from_json_as(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) fail(source, "config JSON is not an object");
  C cfg;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (is_group<C>(it.key())) {
      if (!it.value().is_object()) fail(source, "config key '" + it.key() + "' is not an object");
      for (auto q = it.value().begin(); q != it.value().end(); ++q) {
        std::string key = it.key() + "." + q.key();
        bool ok = with_field(cfg, key, [&](auto& field) { set_from_json(field, q.value(), key, source); });
        if (!ok) fail(source, "unknown config key '" + key + "'");
      }
      continue;
    }
    bool ok = with_field(cfg, it.key(), [&](auto& field) { set_from_json(field, it.value(), it.key(), source); });
    if (!ok) fail(source, "unknown config key '" + it.key() + "'");
  }
  validate_config(cfg, source);
  return cfg;
}

#define HA2G_INSTANTIATE_CONFIG(C)                                                              \
  template C parse_config_yaml<C>(const std::string&, const std::string&);                      \
  template C load_config_yaml<C>(const std::string&);                                           \
  template void apply_config_override<C>(C&, const std::string&, const std::string&);           \
  template std::string config_yaml<C>(const C&);                                                \
  template std::string config_fields_help<C>();                                                 \
  template nlohmann::json config_json<C>(const C&);                                             \
  template C config_from_json_as<C>(const nlohmann::json&, const std::string&);
HA2G_INSTANTIATE_CONFIG(ModelConfig)
HA2G_INSTANTIATE_CONFIG(AeConfig)
#undef HA2G_INSTANTIATE_CONFIG

void validate_config(const ModelConfig& c, const std::string& source) {
  auto need = [&](bool ok, const std::string& key, const std::string& what) {
    if (!ok) fail(source, "key '" + key + "': " + what);
  };
  auto one_of = [&](const std::string& v, std::initializer_list<const char*> allowed, const std::string& key) {
    for (auto a : allowed)
      if (v == a) return;
    std::string list;
    for (auto a : allowed) list += std::string(list.empty() ? "" : " | ") + a;
    fail(source, "key '" + key + "': '" + v + "' is not one of " + list);
  };
  one_of(c.dataset, {"ted_expressive", "ted_gesture"}, "dataset");
  one_of(c.pose_representation, {"3d_vec"}, "pose_representation");
  const Skeleton& sk = skeleton_by_name(c.dataset);
  need(c.pose_dim == 0 || c.pose_dim == sk.pose_dim(), "pose_dim",
       std::to_string(c.pose_dim) + " does not match dataset " + c.dataset + " (" + std::to_string(sk.pose_dim()) + ")");
  need(c.mean_dir_vec.empty() || int64_t(c.mean_dir_vec.size()) == sk.pose_dim(), "mean_dir_vec",
       "has " + std::to_string(c.mean_dir_vec.size()) + " values, expected " + std::to_string(sk.pose_dim()));
  need(c.mean_pose.empty() || int64_t(c.mean_pose.size()) == 3 * sk.n_joints, "mean_pose",
       "has " + std::to_string(c.mean_pose.size()) + " values, expected " + std::to_string(3 * sk.n_joints));
  if (c.holistic)
    need(c.n_levels == 0 || c.n_levels == 1, "n_levels", "must be 0 or 1 with holistic: true");
  else
    need(c.n_levels == 0 || c.n_levels == sk.n_levels(), "n_levels",
         std::to_string(c.n_levels) + " does not match the " + c.dataset + " hierarchy (" +
             std::to_string(sk.n_levels()) + " levels)");
  need(c.hidden_size >= 2 && c.hidden_size <= 8192, "hidden_size", "must be in [2, 8192]");
  need(c.n_layers >= 1 && c.n_layers <= 16, "n_layers", "must be in [1, 16]");
  need(c.dropout_prob >= 0 && c.dropout_prob < 1, "dropout_prob", "must be in [0, 1)");
  need(c.n_poses == 34, "n_poses", "only 34-frame windows are supported (the audio encoder heads and D are sized for 34)");
  need(c.n_pre_poses >= 0 && c.n_pre_poses < c.n_poses, "n_pre_poses", "must be in [0, n_poses)");
  need(c.motion_resampling_framerate > 0 && c.motion_resampling_framerate <= 1000, "motion_resampling_framerate",
       "must be in (0, 1000]");
  need(c.subdivision_stride >= 1, "subdivision_stride", "must be >= 1");
  need(c.loader_workers >= 0 && c.loader_workers <= 256, "loader_workers", "must be in [0, 256]");
  need(c.wordembed_dim >= 1 && c.wordembed_dim <= 4096, "wordembed_dim", "must be in [1, 4096]");
  need(c.latent_dim >= 1 && c.latent_dim <= 4096, "latent_dim", "must be in [1, 4096]");
  need(c.epochs >= 0, "epochs", "must be >= 0");
  need(c.batch_size >= 1 && c.batch_size <= 1000000, "batch_size", "must be in [1, 1e6]");
  need(c.eval_batch_size >= 1 && c.eval_batch_size <= 1000000, "eval_batch_size", "must be in [1, 1e6]");
  need(c.learning_rate > 0, "learning_rate", "must be > 0");
  need(c.discriminator_lr_weight >= 0, "discriminator_lr_weight", "must be >= 0");
  need(c.adam_beta1 >= 0 && c.adam_beta1 < 1, "adam_beta1", "must be in [0, 1)");
  need(c.adam_beta2 >= 0 && c.adam_beta2 < 1, "adam_beta2", "must be in [0, 1)");
  need(c.checkpoint_every >= 1, "checkpoint_every", "must be >= 1");
  need(c.z_size >= 1 && c.z_size <= 1024, "z_size", "must be in [1, 1024]");
  need(c.speaker_embed_size >= 1 && c.speaker_embed_size <= 1024, "speaker_embed_size", "must be in [1, 1024]");
  need(c.feat_size == 32, "feat_size", "only 32 is supported (published audio/text feature size)");
  need(c.n_mels == 128, "n_mels", "only 128 mel bands are supported (the audio encoder heads are sized for 128)");
  need(c.spec_frames == 69 || c.spec_frames == 70, "spec_frames", "must be 69 or 70");
  need(c.n_words >= 0 && c.n_words <= 50000000, "n_words", "must be in [0, 5e7]");
  need(c.n_speakers >= 0 && c.n_speakers <= 10000000, "n_speakers", "must be in [0, 1e7]");
  need(c.n_ref_frames >= 1 && c.n_ref_frames <= 64, "n_ref_frames", "must be in [1, 64]");
  need(c.id_image_size >= 32 && c.id_image_size <= 512, "id_image_size", "must be in [32, 512]");
  need(c.loss_warmup >= -1, "loss_warmup", "must be >= -1");
  need(c.huber_beta > 0, "huber_beta", "must be > 0");
  need(c.diversity_huber_beta > 0, "diversity_huber_beta", "must be > 0");
  need(c.physical_clamp_eps >= 0 && c.physical_clamp_eps < 1, "physical_clamp_eps", "must be in [0, 1)");
}

const Skeleton& config_skeleton(const ModelConfig& cfg) { return skeleton_by_name(cfg.dataset); }

int num_levels(const ModelConfig& cfg) { return cfg.holistic ? 1 : config_skeleton(cfg).n_levels(); }

std::vector<std::vector<int>> config_level_bones(const ModelConfig& cfg) {
  const Skeleton& sk = config_skeleton(cfg);
  if (cfg.holistic) return {sk.level_bones.back()};
  return sk.level_bones;
}

std::vector<int64_t> config_level_dims(const ModelConfig& cfg) {
  std::vector<int64_t> d;
  for (const auto& b : config_level_bones(cfg)) d.push_back(3 * int64_t(b.size()));
  return d;
}

int64_t generator_input_size(const ModelConfig& cfg, int64_t level_dim) {
  int64_t n = level_dim + 1;
  if (cfg.input_context == InputContext::kBoth) n += 2 * cfg.feat_size;
  else if (cfg.input_context != InputContext::kNone) n += cfg.feat_size;
  if (cfg.z_type != ZType::kNone) n += cfg.z_size;
  return n;
}

int64_t config_pose_dim(const ModelConfig& cfg) {
  return cfg.pose_dim > 0 ? cfg.pose_dim : config_skeleton(cfg).pose_dim();
}

ContrastiveLogits config_contrastive_logits(const ModelConfig& cfg) {
  if (cfg.contrastive_logits != ContrastiveLogits::kDataset) return cfg.contrastive_logits;
  // The published TED Gesture training script clamps; the TED-Expressive one does not (DESIGN §14).
  return config_skeleton(cfg).name == "ted_gesture" ? ContrastiveLogits::kInverseClamped : ContrastiveLogits::kInverse;
}

void resolve_config(ModelConfig& cfg) {
  cfg.pose_dim = config_pose_dim(cfg);
  cfg.contrastive_logits = config_contrastive_logits(cfg);
}

void validate_config(const AeConfig& c, const std::string& source) {
  auto need = [&](bool ok, const std::string& key, const std::string& what) {
    if (!ok) fail(source, "key '" + key + "': " + what);
  };
  need(c.dataset == "ted_expressive" || c.dataset == "ted_gesture", "dataset",
       "'" + c.dataset + "' is not one of ted_expressive | ted_gesture");
  const Skeleton& sk = skeleton_by_name(c.dataset);
  need(c.pose_dim == 0 || c.pose_dim == sk.pose_dim(), "pose_dim",
       std::to_string(c.pose_dim) + " does not match dataset " + c.dataset + " (" + std::to_string(sk.pose_dim()) + ")");
  need(c.n_poses == 34, "n_poses", "only 34-frame windows are supported");
  need(c.latent_dim >= 1 && c.latent_dim <= 4096, "latent_dim", "must be in [1, 4096]");
  need(c.linear_leaky_slope >= 0 && c.linear_leaky_slope <= 1, "linear_leaky_slope", "must be in [0, 1]");
  need(c.epochs >= 0, "epochs", "must be >= 0");
  need(c.batch_size >= 1 && c.batch_size <= 1000000, "batch_size", "must be in [1, 1e6]");
  need(c.learning_rate > 0, "learning_rate", "must be > 0");
  need(c.adam_beta1 >= 0 && c.adam_beta1 < 1, "adam_beta1", "must be in [0, 1)");
  need(c.adam_beta2 >= 0 && c.adam_beta2 < 1, "adam_beta2", "must be in [0, 1)");
  need(c.lr_step_epochs >= 1, "lr_step_epochs", "must be >= 1");
  need(c.lr_gamma > 0, "lr_gamma", "must be > 0");
  need(c.cos_weight >= 0, "cos_weight", "must be >= 0");
}

void resolve_config(AeConfig& cfg) {
  if (cfg.pose_dim == 0) cfg.pose_dim = skeleton_by_name(cfg.dataset).pose_dim();
}

}  // namespace ha2g
