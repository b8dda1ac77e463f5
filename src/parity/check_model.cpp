// Parity checkers for the networks: audio encoder, text encoder, generator levels, cascade, discriminator,
// motion autoencoder — eval mode (stock and fast GRU paths) and train mode (BN batch statistics) where stored.
#include <functional>
#include <map>
#include <set>

#include "model/audio_encoder.h"
#include "model/config.h"
#include "model/discriminator.h"
#include "model/motion_ae.h"
#include "model/forward.h"
#include "model/generator.h"
#include "model/ha2g_model.h"
#include "model/text_encoder.h"
#include "model/weights.h"
#include "parity/checks.h"

namespace ha2g::parity {
namespace {

using Outputs = std::map<std::string, torch::Tensor>;

// Compares every "out.<name>" we computed with the fixture's stored tolerance, and reports each stored
// output we did not compute as a failure (so nothing is silently left unchecked).
void check_all(const Fixture& f, Report& r, const Outputs& got, const std::set<std::string>& ignore = {}) {
  for (const auto& [key, t] : f.file.tensors) {
    if (key.rfind("out.", 0) != 0) continue;
    const std::string name = key.substr(4);
    if (ignore.count(name)) continue;
    auto it = got.find(name);
    if (it == got.end()) {
      r.check_true(name, false, "not computed by the checker");
      continue;
    }
    r.check_out(f, name, it->second);
  }
}

// A second computation of some outputs (e.g. the fast GRU path), checked against the same expected values.
void check_variant(const Fixture& f, Report& r, const Outputs& got, const std::string& tag) {
  for (const auto& [name, t] : got) r.check(name + " [" + tag + "]", t, f.out(name), f.tol("out." + name));
}

int64_t cfg_int(const nlohmann::json& c, const char* key, int64_t def) {
  return c.contains(key) && c[key].is_number_integer() ? c[key].get<int64_t>() : def;
}

}  // namespace

void check_audio_encoder(const Fixture& f, Report& r) {
  const int64_t n_spk = cfg_int(f.config, "n_speakers", 11), L = cfg_int(f.config, "pose_level", 6);
  HierarchicalWavEncoder enc(AudioEncoderOptions(n_spk, L).out_size(cfg_int(f.config, "nOut", 32)));
  load_state_dict(*enc, f.module_weights("audio"), f.path);
  Outputs got;
  auto put = [&](const std::string& pre, const AudioFeatures& a) {
    got[pre + "weight"] = a.weight;
    got[pre + "feat_low"] = a.low;
    got[pre + "feat_mid"] = a.mid;
    got[pre + "feat_high"] = a.high;
    for (size_t i = 0; i < a.blend.size(); ++i) got[pre + "blend_" + std::to_string(i)] = a.blend[i];
  };
  {
    torch::NoGradGuard ng;
    enc->eval();
    auto a = enc->forward(f.in("spec"), f.in("vid"));
    put("", a);
    got["dbg.layer3"] = a.layer3;
    got["dbg.layer4"] = a.layer4;
    got["dbg.style_logits"] = a.style_logits;
    // Train mode: BatchNorm batch statistics and running-stat updates.
    enc->train();
    put("train.", enc->forward(f.in("spec"), f.in("vid")));
    for (const auto& [k, v] : state_dict(*enc)) got["train_state." + k] = v;
  }
  check_all(f, r, got);
}

void check_text_encoder(const Fixture& f, Report& r) {
  const auto& c = f.config;
  TextEncoderTCN enc(TextEncoderTCNOptions(cfg_int(c, "n_words", 30), cfg_int(c, "hidden_size", 300), cfg_int(c, "n_layers", 4))
                         .embed_size(cfg_int(c, "embed_size", 300))
                         .kernel_size(cfg_int(c, "kernel_size", 2))
                         .out_size(cfg_int(c, "out_size", 32)));
  load_state_dict(*enc, f.module_weights("text"), f.path);
  torch::NoGradGuard ng;
  enc->eval();
  Outputs got;
  got["text_feat"] = enc->forward(f.in("text"));
  got["dbg.tcn"] = enc->forward_tcn(f.in("text"));
  check_all(f, r, got);
}

void check_generator_levels(const Fixture& f, Report& r) {
  ModelConfig cfg = fixture_model_config(f);
  const auto dims = config_level_dims(cfg);
  Outputs got, fast;
  for (size_t k = 0; k < dims.size(); ++k) {
    const std::string l = std::to_string(k + 1);
    PoseGenerator g(generator_options(cfg, int(k)));
    load_state_dict(*g, f.module_weights("g" + l), f.path);
    g->eval();
    torch::NoGradGuard ng;
    g->gru_backend = GruBackend::Stock;
    auto o = g->forward(f.in("pre_seq_l" + l), f.in("text"), f.in("blend_l" + l), f.in("vid"), f.in("eps_l" + l));
    got["out_l" + l] = o.out;
    got["z_l" + l] = o.z;
    got["mu_l" + l] = o.mu;
    got["logvar_l" + l] = o.logvar;
    got["dbg.text_feat_l" + l] = o.text_feat;
    g->gru_backend = GruBackend::Fast;
    fast["out_l" + l] =
        g->forward(f.in("pre_seq_l" + l), f.in("text"), f.in("blend_l" + l), f.in("vid"), f.in("eps_l" + l)).out;
  }
  check_all(f, r, got);
  check_variant(f, r, fast, "fast GRU");
}

void check_cascade(const Fixture& f, Report& r) {
  ModelConfig cfg = fixture_model_config(f);
  HA2GModel model(cfg);
  for (int k = 0; k < model->n_levels(); ++k)
    load_state_dict(*model->generator(k), f.module_weights("g" + std::to_string(k + 1)), f.path);
  model->eval();
  const int L = model->n_levels();
  // The fixture gives each level's audio blend: the window's audio side is precomputed.
  WindowAudio audio;
  WindowInputs in;
  for (int k = 1; k <= L; ++k) {
    audio.levels.push_back(f.in("blend_l" + std::to_string(k)));
    in.eps.push_back(f.in("eps_l" + std::to_string(k)));
  }
  in.audio = audio;
  in.text = f.in("text");
  in.vid = f.in("vid");
  in.seed = f.in("target");
  Outputs got, fast;
  torch::NoGradGuard ng;
  model->set_gru_backend(GruBackend::Stock);
  const CascadeOutput c = forward_window(model, in).cascade;
  for (int k = 0; k < L; ++k) {
    const std::string l = std::to_string(k + 1);
    got["target_l" + l] = level_target(cfg, k, f.in("target"));
    got["pre_seq_l" + l] = c.pre_seq[size_t(k)];
    got["out_l" + l] = c.out[size_t(k)];
  }
  got["loss_l1"] = torch::l1_loss(c.final_out(), f.in("target"));
  model->set_gru_backend(GruBackend::Fast);
  const CascadeOutput cf = forward_window(model, in).cascade;
  for (int k = 0; k < L; ++k) fast["out_l" + std::to_string(k + 1)] = cf.out[size_t(k)];
  check_all(f, r, got);
  check_variant(f, r, fast, "fast GRU");
}

void check_discriminator(const Fixture& f, Report& r) {
  const int64_t in_size = cfg_int(f.config, "input_size", 126);
  Discriminator d(DiscriminatorOptions(in_size).hidden_size(cfg_int(f.config, "gru_hidden", 64)).n_layers(cfg_int(f.config, "gru_layers", 4)));
  load_state_dict(*d, f.module_weights("dis"), f.path);
  Outputs got, fast;
  torch::NoGradGuard ng;
  d->eval();
  torch::Tensor logit, pre;
  d->gru_backend = GruBackend::Stock;
  got["prob"] = d->forward(f.in("poses"), &logit, &pre);
  got["dbg.logit"] = logit;
  got["dbg.pre_conv"] = pre;
  d->gru_backend = GruBackend::Fast;
  fast["prob"] = d->forward(f.in("poses"));
  // Train mode as the fixture ran it: BN batch statistics, the hard-coded GRU dropout set to 0.
  Discriminator dt(DiscriminatorOptions(in_size).gru_dropout(0.0));
  load_state_dict(*dt, f.module_weights("dis"), f.path);
  dt->train();
  got["train.prob"] = dt->forward(f.in("poses"));
  check_all(f, r, got);
  check_variant(f, r, fast, "fast GRU");
}

void check_motion_ae(const Fixture& f, Report& r) {
  MotionAE ae(MotionAEOptions(cfg_int(f.config, "pose_dim", 126)).latent_dim(cfg_int(f.config, "latent_dim", 128)));
  load_state_dict(*ae, f.module_weights("motion_ae"), f.path);
  torch::NoGradGuard ng;
  ae->eval();
  auto o = ae->forward(f.in("poses"));
  check_all(f, r, {{"latent", o.latent}, {"recon", o.recon}});
}

}  // namespace ha2g::parity
