// Parity checker for the import area: a checkpoint written by the published training code's own save call
// (fixture kind official_checkpoint) is read without Python and every tensor compared bit for bit.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <set>

#include "common/error.h"
#include "convert/import.h"
#include "modelfile/model_file.h"
#include "model/weights.h"
#include "parity/checks.h"

namespace ha2g::parity {
namespace fs = std::filesystem;

namespace {

bool bit_identical(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.scalar_type() != b.scalar_type() || a.sizes() != b.sizes()) return false;
  torch::Tensor x = a.contiguous(), y = b.contiguous();
  return std::memcmp(x.data_ptr(), y.data_ptr(), size_t(x.numel()) * x.element_size()) == 0;
}

std::string our_name(const std::string& published) {
  size_t dot = published.find('.');
  std::string dict = published.substr(0, dot), rest = published.substr(dot + 1);
  if (dict.rfind("gen_dict_", 0) == 0) return "g" + dict.substr(9) + "." + rest;
  if (dict == "audio_dict") return "audio." + rest;
  if (dict == "text_dict") return "text." + rest;
  if (dict == "dis_dict") return "dis." + rest;
  return "";
}

}  // namespace

void check_official_checkpoint(const Fixture& f, Report& r) {
  const fs::path dir = fs::path(f.path).parent_path();
  const std::string bin = (dir / f.file.meta("checkpoint")).string();
  convert::PublishedCheckpoint ck = convert::read_published_checkpoint(bin, true);

  // Expected tensors: sibling fixture tensors named by tensors_from, then this file's exp.<key>.
  std::map<std::string, torch::Tensor> expected;
  std::map<std::string, TensorFile> files;
  nlohmann::json from = f.meta_json("tensors_from");
  if (from.is_object())
    for (const auto& [key, src] : from.items()) {
      const std::string file = src.at(0).get<std::string>(), name = src.at(1).get<std::string>();
      if (!files.count(file)) files.emplace(file, load_safetensors((dir / file).string()));
      expected[key] = files.at(file).at(name);
    }
  for (const auto& [k, t] : f.file.tensors)
    if (k.rfind("exp.", 0) == 0) expected[k.substr(4)] = t;
  std::map<std::string, std::string> aliases;
  nlohmann::json al = f.meta_json("aliases");
  if (al.is_object())
    for (const auto& [k, v] : al.items()) aliases[k] = v.get<std::string>();

  // Every state-dict entry: bit-identical to its expected tensor, or a listed alias. One line per dict.
  std::map<std::string, torch::Tensor> got_all;
  std::set<std::string> seen;
  for (const auto& [dict, sd] : ck.state_dicts) {
    int bad = 0, n = 0;
    std::string first_bad;
    for (const auto& [k, t] : sd) {
      const std::string key = dict + "." + k;
      seen.insert(key);
      got_all[key] = t;
      if (aliases.count(key)) continue;
      ++n;
      auto it = expected.find(key);
      if (it == expected.end() || !bit_identical(t, it->second)) {
        if (!bad++) first_bad = key + (it == expected.end() ? " (not expected)" : " (differs)");
      }
    }
    r.check_true(dict + " (" + std::to_string(n) + " tensors bit-identical)", bad == 0, bad ? first_bad : "");
  }
  int missing = 0;
  std::string first_missing;
  for (const auto& [k, t] : expected)
    if (!seen.count(k) && !missing++) first_missing = k;
  for (const auto& [k, t] : aliases)
    if (!seen.count(k) && !missing++) first_missing = k;
  r.check_true("coverage (every expected entry present)", missing == 0, missing ? first_missing : "");
  // Aliases: exactly the listed pairs share storage views, and each aliased tensor equals its target.
  bool alias_ok = ck.aliases == aliases;
  for (const auto& [a, b] : aliases)
    alias_ok = alias_ok && got_all.count(a) && got_all.count(b) && got_all[a].is_alias_of(got_all[b]) && bit_identical(got_all[a], got_all[b]);
  r.check_true("aliases (" + std::to_string(aliases.size()) + " storage-sharing keys)", alias_ok,
               alias_ok ? "" : std::to_string(ck.aliases.size()) + " found");

  // Vocabularies, epoch, pose_dim, args.
  auto w2i = [&](const char* key) {
    std::map<std::string, int64_t> m;
    nlohmann::json j = f.meta_json(key);
    if (j.is_object())
      for (const auto& [w, i] : j.items()) m[w] = i.get<int64_t>();
    return m;
  };
  r.check_true("lang_model.word2index", ck.lang.word2index == w2i("lang_word2index"));
  r.check_true("lang_model.n_words", std::to_string(ck.lang.n_words) == f.file.meta("lang_n_words"));
  r.check_true("speaker_model.word2index", ck.speaker.word2index == w2i("speaker_word2index"));
  r.check_true("speaker_model.n_words", std::to_string(ck.speaker.n_words) == f.file.meta("speaker_n_words"));
  r.check_true("epoch", std::to_string(ck.epoch) == f.file.meta("epoch"));
  r.check_true("pose_dim", std::to_string(ck.pose_dim) == f.file.meta("pose_dim"));
  r.check_true("args", ck.args == f.meta_json("args"));

  // Config and the written model file: every tensor lands under our name, identical, with or without the
  // shared-embedding quirk.
  ModelConfig cfg = convert::config_from_published(ck, {});
  const nlohmann::json args = f.meta_json("args");
  r.check_true("config (hidden_size, n_layers, n_words, n_speakers, dataset)",
               cfg.hidden_size == args.value("hidden_size", -1) && cfg.n_layers == args.value("n_layers", -1) &&
                   cfg.n_words == ck.lang.n_words && cfg.n_speakers == ck.speaker.n_words && cfg.dataset == f.file.meta("dataset"));
  const std::string tmp = (fs::temp_directory_path() / ("ha2g_parity_import_" + std::to_string(::getpid()) + ".safetensors")).string();
  for (bool shared : {false, true}) {
    convert::ImportOptions o;
    o.shared_word_embedding = shared;
    o.quiet = true;
    const std::string label = shared ? "model file (shared-embedding quirk)" : "model file (own embeddings)";
    try {
      convert::import_checkpoint(bin, tmp, o);
      LoadedModel m = load_model_file(tmp);
      StateDict sd = state_dict(*m.model);
      int bad = 0;
      std::string first;
      for (const auto& [k, t] : expected) {
        std::string ours = our_name(k);
        torch::Tensor want = t;
        int levels = num_levels(m.config);
        if (shared && k.rfind("gen_dict_", 0) == 0 && k.find(".text_encoder.embedding.weight") != std::string::npos)
          want = expected.at("gen_dict_" + std::to_string(levels) + ".text_encoder.embedding.weight");
        auto it = sd.find(ours);
        if (it == sd.end() || !bit_identical(it->second.to(want.scalar_type()), want))
          if (!bad++) first = ours;
      }
      r.check_true(label, bad == 0 && m.info.words.size() == size_t(cfg.n_words) && m.config.quirks.shared_word_embedding == shared,
                   bad ? first : "");
    } catch (const std::exception& e) {
      r.check_true(label, false, e.what());
    }
    std::error_code ec;
    fs::remove(tmp, ec);
  }
}

}  // namespace ha2g::parity
