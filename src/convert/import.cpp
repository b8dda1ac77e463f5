// Published checkpoint → our model / FGD-net file (see import.h).
#include "convert/import.h"

#include <filesystem>
#include <regex>
#include <set>

#include "common/error.h"
#include "modelfile/model_file.h"
#include "model/discriminator.h"
#include "model/model_size.h"
#include "model/motion_ae.h"
#include "baselines/feature_net.h"
#include "model/ha2g_model.h"

namespace ha2g::convert {
namespace {

// "gen_dict_3" → 3; 0 when not a level dict.
int level_of(const std::string& dict) {
  static const std::regex re("gen_dict_([1-9][0-9]?)");
  std::smatch m;
  return std::regex_match(dict, m, re) ? std::stoi(m[1].str()) : 0;
}

std::string our_prefix(const std::string& dict) {
  if (int k = level_of(dict)) return "g" + std::to_string(k) + ".";
  if (dict == "audio_dict") return "audio.";
  if (dict == "text_dict") return "text.";
  if (dict == "dis_dict") return "dis.";
  if (dict == "gen_dict") return "gen.";  // a baseline's generator (BaselineModel's gen.*)
  return "";
}

// Nested numeric arrays (the published mean_pose is a list of 1-element lists) → flat doubles.
bool flatten_numbers(const nlohmann::json& v, std::vector<double>& out, int depth = 0) {
  if (depth > 4) return false;
  if (v.is_number()) {
    out.push_back(v.get<double>());
    return true;
  }
  if (!v.is_array()) return false;
  for (const auto& e : v)
    if (!flatten_numbers(e, out, depth + 1)) return false;
  return true;
}

const torch::Tensor* find_tensor(const PublishedCheckpoint& ck, const std::string& dict, const std::string& name) {
  auto it = ck.state_dicts.find(dict);
  if (it == ck.state_dicts.end()) return nullptr;
  for (const auto& [k, t] : it->second)
    if (k == name) return &t;
  return nullptr;
}

// Published state dicts → our names, keeping only what the model has; an alias is dropped only after checking
// that the tensor it repeats is kept.
StateDict map_names(const PublishedCheckpoint& ck, const std::set<std::string>& expected, int64_t* dropped) {
  StateDict out;
  std::vector<std::string> unknown;
  for (const auto& [dict, sd] : ck.state_dicts) {
    const std::string pre = our_prefix(dict);
    if (pre.empty()) continue;  // a state dict HA2G does not use (listed by --info); not ours to import
    for (const auto& [k, t] : sd) {
      const std::string ours = pre + k;
      if (expected.count(ours)) {
        out[ours] = t;
        continue;
      }
      auto al = ck.aliases.find(dict + "." + k);
      if (al != ck.aliases.end()) {
        const std::string& target = al->second;
        const std::string target_ours = pre + target.substr(dict.size() + 1);
        if (!expected.count(target_ours))
          fail(ck.source, "'" + dict + "." + k + "' aliases '" + target + "', which the model does not have");
        if (dropped) ++*dropped;
        continue;
      }
      unknown.push_back(dict + "." + k);
    }
  }
  if (!unknown.empty()) {
    std::string list;
    for (size_t i = 0; i < unknown.size() && i < 12; ++i) list += (i ? ", " : "") + unknown[i];
    if (unknown.size() > 12) list += ", ... (" + std::to_string(unknown.size()) + " in all)";
    fail(ck.source, "tensors our model does not have (wrong checkpoint kind or config?): " + list);
  }
  return out;
}

void apply_shared_embedding(StateDict& sd, int levels) {
  const std::string last = "g" + std::to_string(levels) + ".text_encoder.embedding.weight";
  auto it = sd.find(last);
  if (it == sd.end()) return;  // input_context without text: no embeddings
  for (int k = 1; k < levels; ++k) {
    auto e = sd.find("g" + std::to_string(k) + ".text_encoder.embedding.weight");
    if (e != sd.end() && e->second.sizes() == it->second.sizes()) e->second = it->second;
  }
}

std::set<std::string> names_of(const torch::nn::Module& m) {
  std::set<std::string> s;
  for (const auto& [k, v] : state_dict(m)) s.insert(k);
  return s;
}

std::vector<double> vec_or_empty(const nlohmann::json& args, const char* key) {
  std::vector<double> v;
  if (args.contains(key) && !flatten_numbers(args[key], v)) v.clear();
  return v;
}

// The metadata of an imported model file (HA2G or baseline): vocabularies, mean pose, where it came from.
ModelFileInfo model_file_info(const PublishedCheckpoint& ck, const std::string& in, nlohmann::json training,
                              const ImportSummary& s) {
  ModelFileInfo info;
  info.hint = "imported from the published checkpoint " + std::filesystem::path(in).filename().string() + " (epoch " +
              std::to_string(ck.epoch) + ")";
  if (ck.lang.present) info.words = ck.lang.index2word;
  if (ck.speaker.present) info.speakers = ck.speaker.index2word;
  // Published Vocab objects leave unused rows without a name (speaker row 0); name them so lists stay aligned.
  for (size_t i = 0; i < info.words.size(); ++i)
    if (info.words[i].empty()) info.words[i] = "<unused_" + std::to_string(i) + ">";
  for (size_t i = 0; i < info.speakers.size(); ++i)
    if (info.speakers[i].empty()) info.speakers[i] = "<unused_" + std::to_string(i) + ">";
  info.mean_dir_vec = vec_or_empty(ck.args, "mean_dir_vec");
  info.mean_pose = vec_or_empty(ck.args, "mean_pose");
  training["unmapped_args"] = s.unmapped_args;
  info.training = training;
  return info;
}

SaveModelOptions save_options(const ImportOptions& opts) {
  SaveModelOptions so;
  so.float16 = opts.float16;
  so.include_discriminator = opts.include_discriminator;
  return so;
}

// Counts what is written (the discriminator only when it is).
void count_written(const StateDict& sd, const ImportOptions& opts, ImportSummary& s) {
  for (const auto& [k, t] : sd)
    if (opts.include_discriminator || k.rfind("dis.", 0) != 0) {
      ++s.tensors;
      s.values += t.numel();
    }
}

}  // namespace

std::string detect_kind(const PublishedCheckpoint& ck) {
  bool levels = false;
  for (const auto& [k, sd] : ck.state_dicts) levels = levels || level_of(k) > 0;
  if (levels) return "ha2g";
  // The baselines' train.py saves the vocabularies with gen_dict; train_feature_extractor.py saves none (and
  // its TED-Expressive config even says model: multimodal_context, so args.model cannot tell them apart).
  // train.py with config/gesture_autoencoder.yml saves the TED Gesture FGD network with the vocabularies:
  // args.model names it.
  if (ck.state_dicts.count("gen_dict")) {
    if (ck.args.is_object() && ck.args.contains("model") && ck.args["model"] == "gesture_autoencoder") return "ae";
    return ck.lang.present ? "baseline" : "ae";
  }
  fail(ck.source, "neither gen_dict_1.. (HA2G generator) nor gen_dict (baseline or FGD autoencoder) found: not a published HA2G checkpoint");
}

ModelConfig config_from_published(const PublishedCheckpoint& ck, const ImportOptions& opts, std::vector<std::string>* unmapped) {
  nlohmann::json j = config_to_json(ModelConfig{});
  std::vector<std::string> skipped;
  for (const auto& [k, v] : ck.args.items()) {
    if (!j.contains(k) || k == "quirks" || v.is_null()) {
      if (!v.is_null()) skipped.push_back(k);
      continue;
    }
    nlohmann::json& d = j[k];
    bool ok = true;
    if (d.is_array()) {
      std::vector<double> flat;
      ok = flatten_numbers(v, flat);
      if (ok) d = flat;
    } else if (d.is_boolean()) {
      ok = v.is_boolean();
      if (ok) d = v;
    } else if (d.is_number_integer()) {
      // A float is taken only when it is an integer that fits: int64_t(1e300) or of NaN is undefined.
      ok = v.is_number_integer() || (v.is_number_float() && v.get<double>() == std::floor(v.get<double>()) &&
                                     std::fabs(v.get<double>()) < 9.2e18);
      if (ok && v.is_number_float()) d = int64_t(v.get<double>());
      if (ok && v.is_number_integer()) d = v.get<int64_t>();
    } else if (d.is_number()) {
      ok = v.is_number();
      if (ok) d = v.get<double>();
    } else if (d.is_string()) {
      ok = v.is_string();
      if (ok) d = v;
    } else {
      ok = false;
    }
    if (!ok) skipped.push_back(k + " (type)");
  }
  // pose_dim decides the skeleton: 126 = TED-Expressive (43 joints), 27 = TED Gesture (10 joints).
  int64_t pose_dim = ck.pose_dim > 0 ? ck.pose_dim : j.value("pose_dim", int64_t(0));
  if (pose_dim == 126) j["dataset"] = "ted_expressive";
  else if (pose_dim == 27) j["dataset"] = "ted_gesture";
  else fail(ck.source, "pose_dim " + std::to_string(pose_dim) + " is neither 126 (TED-Expressive) nor 27 (TED Gesture)");
  j["pose_dim"] = pose_dim;

  // Vocabulary sizes: the Vocab objects, else the embedding tables themselves.
  int64_t n_words = ck.lang.present ? ck.lang.n_words : 0;
  int64_t n_spk = ck.speaker.present ? ck.speaker.n_words : 0;
  int64_t embed = 0;
  // HA2G's level 1 and text encoder; the baselines' Trimodal, Joint Embedding and Seq2Seq generators.
  for (const auto& [dict, name] : {std::pair{"gen_dict_1", "text_encoder.embedding.weight"},
                                   {"text_dict", "text_encoder.embedding.weight"},
                                   {"gen_dict", "text_encoder.embedding.weight"},
                                   {"gen_dict", "context_encoder.text_encoder.embedding.weight"},
                                   {"gen_dict", "encoder.embedding.weight"}})
    if (const torch::Tensor* t = find_tensor(ck, dict, name); t && t->dim() == 2) {
      if (!n_words) n_words = t->size(0);
      embed = t->size(1);
    }
  if (const torch::Tensor* t = find_tensor(ck, "text_dict", "embedding.weight"); t && t->dim() == 2 && !embed) embed = t->size(1);
  for (const char* dict : {"gen_dict_1", "gen_dict"})
    if (const torch::Tensor* t = find_tensor(ck, dict, "speaker_embedding.0.weight"); t && t->dim() == 2 && !n_spk) n_spk = t->size(0);
  if (const torch::Tensor* t = find_tensor(ck, "audio_dict", "feat_extractor.speaker_embedding.weight"); t && t->dim() == 2 && !n_spk)
    n_spk = t->size(0);
  if (n_words > 0) j["n_words"] = n_words;
  if (n_spk > 0) j["n_speakers"] = n_spk;
  if (embed > 0) j["wordembed_dim"] = embed;
  j["quirks"]["shared_word_embedding"] = opts.shared_word_embedding;

  ModelConfig cfg = config_from_json(j, ck.source + " (args)");
  validate_config(cfg, ck.source + " (args)");
  // The config comes from the file: refuse a model the file's tensors cannot fill before building it.
  int64_t values = 0;
  for (const auto& [k, sd] : ck.state_dicts)
    for (const auto& [name, t] : sd) values += t.numel();
  const std::string kind = detect_kind(ck);
  // The bound is HA2G's (six levels): for a baseline only its upper limit applies, not the match with the file.
  check_model_size(cfg, ck.source + " (args)", kind == "baseline" ? -1 : values);
  if (kind == "baseline" && cfg.model == ModelKind::kHierarchy)
    fail(ck.source, "args.model is " + std::string(enum_name(cfg.model)) +
                        " but the checkpoint has a baseline's layout (gen_dict with vocabularies)");
  if (kind == "ha2g" && cfg.model != ModelKind::kHierarchy)
    fail(ck.source, "args.model is " + std::string(enum_name(cfg.model)) + " but the checkpoint has HA2G's generator levels");
  if (kind == "ha2g") {
    int levels = 0;
    for (const auto& [k, sd] : ck.state_dicts) levels = std::max(levels, level_of(k));
    if (levels != num_levels(cfg))
      fail(ck.source, "checkpoint has " + std::to_string(levels) + " generator levels, the " + cfg.dataset + " config expects " +
                          std::to_string(num_levels(cfg)));
  }
  if (unmapped) *unmapped = skipped;
  return cfg;
}

StateDict map_generator_state(const PublishedCheckpoint& ck, const ImportOptions& opts) {
  ModelConfig cfg = config_from_published(ck, opts);
  HA2GModel model(cfg);
  StateDict sd = map_names(ck, names_of(*model), nullptr);
  if (opts.shared_word_embedding) apply_shared_embedding(sd, num_levels(cfg));
  return sd;
}

ImportSummary import_checkpoint(const std::string& in, const std::string& out, const ImportOptions& opts) {
  PublishedCheckpoint ck = read_published_checkpoint(in, true);
  ImportSummary s;
  s.kind = opts.kind == "auto" ? detect_kind(ck) : opts.kind;
  if (s.kind != "ha2g" && s.kind != "ae" && s.kind != "baseline")
    fail("--kind", "must be ha2g, baseline, ae or auto (got '" + opts.kind + "')");
  if (const std::string found = detect_kind(ck); s.kind != found)
    fail(in, "this is a " +
                 std::string(found == "ae" ? "FGD autoencoder" : found == "baseline" ? "baseline" : "HA2G generator") +
                 " checkpoint, not --kind " + s.kind);

  nlohmann::json training = {{"imported_from", std::filesystem::path(in).filename().string()},
                             {"epoch", ck.epoch},
                             {"published_args", ck.args}};
  if (s.kind == "ae") {
    // pose_dim 126: train_feature_extractor_expressive.py's MotionAE; 27: train_feature_extractor.py's
    // EmbeddingNet(args, 27, n_poses, None, None, None, mode='pose') (TED Gesture; the evaluator's branches).
    const int64_t pose_dim = ck.pose_dim > 0 ? ck.pose_dim : ck.args.value("pose_dim", int64_t(126));
    FeatureNet net;  // published LeakyReLU slope 1.0 (quirk default)
    if (pose_dim == 126)
      net = MotionAE(MotionAEOptions(pose_dim).latent_dim(ck.args.value("latent_dim", int64_t(128))));
    else if (pose_dim == 27)
      net = EmbeddingNet(EmbeddingNetOptions(pose_dim, 1).mode(EmbedMode::Pose));
    else
      fail(in, "FGD network with pose_dim " + std::to_string(pose_dim) +
                   ": neither 126 (TED-Expressive MotionAE) nor 27 (TED Gesture EmbeddingNet)");
    const char* what = pose_dim == 126 ? "MotionAE" : "EmbeddingNet (pose mode)";
    std::set<std::string> expected = names_of(net.module());
    StateDict sd;
    std::vector<std::string> unknown;
    for (const auto& [k, t] : ck.state_dicts.at("gen_dict")) {
      if (expected.count(k)) sd[k] = t;
      else if (!ck.aliases.count("gen_dict." + k)) unknown.push_back(k);
      else ++s.aliases_dropped;
    }
    if (!unknown.empty())
      fail(in, std::string("gen_dict has tensors the ") + what + " does not have: " + unknown.front() +
                   (unknown.size() > 1 ? ", ..." : ""));
    load_state_dict(net.module(), sd, in);  // strict: missing / mis-shaped / non-finite tensors
    net.module().eval();
    for (const auto& [k, t] : sd) s.values += t.numel();
    s.tensors = int64_t(sd.size());
    save_fgd_net_file(out, net, training);
    return s;
  }

  ModelConfig cfg = config_from_published(ck, opts, &s.unmapped_args);
  if (s.kind == "baseline") {
    // Published gen_dict / dis_dict (dis_dict is None for Seq2Seq and Joint Embedding) → gen.* / dis.*.
    BaselineModel model(cfg);
    StateDict sd = map_names(ck, names_of(*model), &s.aliases_dropped);
    load_state_dict(*model, sd, in);  // strict, as for HA2G
    model->eval();
    count_written(sd, opts, s);
    save_baseline_file(out, model, model_file_info(ck, in, training, s), save_options(opts));
    return s;
  }
  HA2GModel model(cfg);
  StateDict sd = map_names(ck, names_of(*model), &s.aliases_dropped);
  if (opts.shared_word_embedding) apply_shared_embedding(sd, num_levels(cfg));
  load_state_dict(*model, sd, in);  // strict: missing / mis-shaped / non-finite tensors are reported together
  model->eval();
  count_written(sd, opts, s);

  ModelFileInfo info = model_file_info(ck, in, training, s);
  save_model_file(out, model, info, save_options(opts));
  return s;
}

}  // namespace ha2g::convert
