// Model files: HA2GModel / baselines / FGD networks ⇄ safetensors with JSON metadata (strict, atomic).
#include "modelfile/model_file.h"

#include <cstdlib>
#include <filesystem>

#include "common/error.h"
#include "common/runtime.h"
#include "io/safetensors.h"
#include "model/model_size.h"
#include "modelfile/model_meta.h"
#include "model/weights.h"
#include "skeleton/skeleton.h"

#ifndef HA2G_SOURCE_MODELS_DIR
#define HA2G_SOURCE_MODELS_DIR ""
#endif

namespace ha2g {
namespace {

bool same_as_table(const std::vector<double>& v, const std::vector<double>& table) {
  if (v.size() != table.size()) return false;
  for (size_t i = 0; i < v.size(); ++i)
    if (std::abs(v[i] - table[i]) > 1e-9) return false;
  return true;
}

std::map<std::string, torch::Tensor> for_storage(const StateDict& sd, bool f16) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& [k, v] : sd) {
    auto t = v.detach().to(torch::kCPU);
    if (f16 && t.is_floating_point()) t = t.to(torch::kFloat16);
    out[k] = t.contiguous();
  }
  return out;
}

// The metadata of a model file (format, config, vocabularies: model_meta); the tensors stay in `tf`.
LoadedModel read_model_meta(const TensorFile& tf, const std::string& path) {
  ModelFileMeta m = parse_model_file_meta(tf, path);
  LoadedModel r;
  r.config = std::move(m.config);
  r.info = std::move(m.info);
  r.has_discriminator = m.has_discriminator;
  return r;
}

// The model file of any network (HA2G or a baseline): its state dict and the config/vocabulary metadata.
void save_model_tensors(const std::string& path, const ModelConfig& cfg, StateDict sd, const ModelFileInfo& info,
                        const SaveModelOptions& opt) {
  if (!opt.include_discriminator)
    for (auto it = sd.begin(); it != sd.end();) it = it->first.rfind("dis.", 0) == 0 ? sd.erase(it) : std::next(it);
  require(info.words.empty() || int64_t(info.words.size()) == cfg.n_words, path,
          "word vocabulary has " + std::to_string(info.words.size()) + " entries but the model has n_words " +
              std::to_string(cfg.n_words));
  require(info.speakers.empty() || int64_t(info.speakers.size()) == cfg.n_speakers, path,
          "speaker list has " + std::to_string(info.speakers.size()) + " entries but the model has n_speakers " +
              std::to_string(cfg.n_speakers));
  std::map<std::string, std::string> meta;
  meta["format"] = kModelFileFormat;
  meta["version"] = std::to_string(kModelFileVersion);
  meta["hint"] = info.hint;
  meta["config"] = config_to_json(cfg).dump();
  meta["words"] = nlohmann::json(info.words).dump();
  meta["speakers"] = nlohmann::json(info.speakers).dump();
  const Skeleton& sk = config_skeleton(cfg);
  if (!info.mean_dir_vec.empty() && !same_as_table(info.mean_dir_vec, sk.mean_dir_vec))
    meta["mean_dir_vec"] = nlohmann::json(info.mean_dir_vec).dump();
  if (!info.mean_pose.empty() && !same_as_table(info.mean_pose, sk.mean_pose))
    meta["mean_pose"] = nlohmann::json(info.mean_pose).dump();
  meta["quirks"] = config_to_json(cfg)["quirks"].dump();
  meta["training"] = info.training.dump();
  meta["dtype"] = opt.float16 ? "F16" : "F32";
  meta["has_discriminator"] = opt.include_discriminator ? "true" : "false";
  save_safetensors(path, for_storage(sd, opt.float16), meta, /*digest=*/true);
}

}  // namespace

void save_model_file(const std::string& path, HA2GModel& model, const ModelFileInfo& info, const SaveModelOptions& opt) {
  save_model_tensors(path, model->config(), state_dict(*model), info, opt);
}

void save_baseline_file(const std::string& path, BaselineModel& model, const ModelFileInfo& info,
                        const SaveModelOptions& opt) {
  save_model_tensors(path, model->config(), state_dict(*model), info, opt);
}

static LoadedModel load_model_impl(const std::string& path, torch::Device device, bool build) {
  // Mapped: the model gets the only resident copy of the weights (loading a full-size file had held the
  // file's tensors and the model at once: 211 MB more peak RSS).
  const TensorFile tf = map_safetensors(path);
  LoadedModel r = read_model_meta(tf, path);
  if (!build) return r;
  require(r.config.model == ModelKind::kHierarchy, path,
          std::string("holds the baseline '") + enum_name(r.config.model) + "', not HA2G");
  int64_t values = 0;  // the config is the file's: a model larger than its tensors is refused unbuilt
  for (const auto& [k, t] : tf.tensors) values += t.numel();
  check_model_size(r.config, path, values);
  r.model = HA2GModel(r.config);
  StateDict sd = tf.tensors;
  if (!r.has_discriminator)  // keep the freshly initialised D (inference does not use it)
    for (auto& [k, v] : state_dict(*r.model->dis, "dis.")) sd.emplace(k, v);
  LoadOptions lo;
  lo.release = [&tf](const torch::Tensor& t) { tf.release(t); };
  load_state_dict(*r.model, sd, path, lo);
  r.model->eval();
  r.model->to(device);
  return r;
}

LoadedModel load_model_file(const std::string& path, torch::Device device) { return load_model_impl(path, device, true); }

LoadedBaseline load_baseline_file(const std::string& path, torch::Device device) {
  const TensorFile tf = map_safetensors(path);  // the model gets the only resident copy of the weights
  LoadedModel m = read_model_meta(tf, path);
  require(m.config.model != ModelKind::kHierarchy, path, "holds an HA2G model, not a baseline");
  LoadedBaseline r;
  r.config = m.config;
  r.info = m.info;
  r.model = BaselineModel(r.config);
  StateDict sd = tf.tensors;
  if (!m.has_discriminator && r.model->discriminator())  // keep the fresh D (inference does not use it)
    for (auto& [k, v] : state_dict(*r.model->discriminator(), "dis.")) sd.emplace(k, v);
  LoadOptions lo;
  lo.release = [&tf](const torch::Tensor& t) { tf.release(t); };
  load_state_dict(*r.model, sd, path, lo);
  r.model->eval();
  r.model->to(device);
  return r;
}

ModelKind model_file_kind(const std::string& path) {
  ModelConfig c;
  read_model_file_info(path, &c);
  return c.model;
}

ModelFileInfo read_model_file_info(const std::string& path, ModelConfig* config) {
  auto r = load_model_impl(path, torch::kCPU, false);
  if (config) *config = r.config;
  return r.info;
}

void save_fgd_net_file(const std::string& path, const FeatureNet& net, const nlohmann::json& info) {
  std::map<std::string, std::string> meta;
  meta["format"] = kFgdNetFileFormat;
  meta["version"] = std::to_string(kModelFileVersion);
  meta["net"] = enum_name(net.kind());
  meta["pose_dim"] = std::to_string(net.pose_dim());
  if (net.kind() == FgdNet::kMotionAE) {
    meta["latent_dim"] = std::to_string(net.motion_ae()->options.latent_dim());
    meta["linear_leaky_slope"] = nlohmann::json(net.motion_ae()->options.linear_leaky_slope()).dump();
  } else {
    meta["linear_leaky_slope"] = nlohmann::json(net.embedding_net()->options.linear_leaky_slope()).dump();
  }
  meta["info"] = info.dump();
  save_safetensors(path, for_storage(state_dict(net.module()), false), meta, /*digest=*/true);
}

FeatureNet load_feature_net_file(const std::string& path, torch::Device device, nlohmann::json* info) {
  TensorFile tf = load_safetensors(path);
  check_file_format(tf, path, kFgdNetFileFormat);
  auto num = [&](const std::string& key) {
    auto j = model_meta_json(tf, key, path, true);
    if (!j.is_number()) fail(path, "metadata '" + key + "' must be a number");
    return j.get<double>();
  };
  const std::string kind = tf.meta("net").empty() ? "motion_ae" : tf.meta("net");
  const double pd = num("pose_dim"), slope = num("linear_leaky_slope");
  require(pd == 126 || pd == 27, path, "pose_dim must be 126 or 27");
  require(slope >= 0 && slope <= 1, path, "linear_leaky_slope must be in [0, 1]");
  FeatureNet net;
  if (kind == "motion_ae") {
    const double ld = num("latent_dim");
    require(ld >= 1 && ld <= 4096 && ld == std::floor(ld), path, "bad latent_dim");
    net = MotionAE(MotionAEOptions(int64_t(pd)).latent_dim(int64_t(ld)).linear_leaky_slope(slope));
  } else if (kind == "embedding_net") {
    net = EmbeddingNet(EmbeddingNetOptions(int64_t(pd), 1).mode(EmbedMode::Pose).linear_leaky_slope(slope));
  } else {
    fail(path, "metadata 'net' is '" + kind + "', not motion_ae or embedding_net");
  }
  load_state_dict(net.module(), tf.tensors, path);
  if (info) {
    auto j = model_meta_json(tf, "info", path, false);
    *info = j.is_null() ? nlohmann::json::object() : j;
  }
  net.module().eval();
  net.module().to(device);
  return net;
}

MotionAE load_fgd_net_file(const std::string& path, torch::Device device, nlohmann::json* info) {
  FeatureNet net = load_feature_net_file(path, device, info);
  require(net.kind() == FgdNet::kMotionAE, path, "holds TED Gesture's EmbeddingNet, not a MotionAE");
  return net.motion_ae();
}

std::string default_model_path() {
  namespace fs = std::filesystem;
  const char* kName = "ha2g_default.safetensors";
  std::vector<std::string> tried;
  if (const char* env = std::getenv("HA2G_MODEL"); env && *env) {
    if (fs::exists(env)) return env;
    tried.push_back(std::string("$HA2G_MODEL=") + env);
  }
  std::error_code ec;
  for (const auto& d : data_dirs("models", HA2G_SOURCE_MODELS_DIR)) {
    fs::path p = (fs::path(d) / kName).lexically_normal();
    if (fs::exists(p, ec)) return p.string();
    tried.push_back(p.string());
  }
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
  fail("--model", std::string("no model given and no default model found (looked at ") + list +
                      "); pass --model FILE or set HA2G_MODEL");
}

}  // namespace ha2g
