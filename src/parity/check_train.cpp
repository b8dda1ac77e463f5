// Parity checker for the train area: one published training iteration (train_step fixture) — every loss
// term, the returned dict, the three cascades, gradients, gradient norms, BN statistics and the Adam steps
// under the fixture's adam_gates rule.
#include <cmath>

#include "common/error.h"
#include "model/config.h"
#include "model/ha2g_model.h"
#include "model/weights.h"
#include "parity/checks.h"
#include "parity/train_checks.h"
#include "train/train_step.h"

namespace ha2g::parity {
namespace {

std::vector<torch::Tensor> level_inputs(const Fixture& f, const std::string& stem, int n) {
  std::vector<torch::Tensor> v;
  for (int k = 1; k <= n; ++k) v.push_back(f.in(stem + std::to_string(k)));
  return v;
}

}  // namespace

void check_train_step(const Fixture& f, Report& r) {
  const ModelConfig cfg = fixture_model_config(f);
  HA2GModel model(cfg);
  StateDict sd;
  for (const auto& [k, v] : f.weights) sd[k.substr(2)] = v;  // "w.audio.x" → "audio.x"
  load_state_dict(*model, sd, f.path);
  disable_dropout(*model);  // the published train mode with every dropout off (the fixture's note)
  model->train();
  const int L = model->n_levels();

  train::Optimizers opt = train::make_optimizers(model, cfg);
  train::StepInputs in;
  in.spec = f.in("spec");
  in.text = f.in("text");
  in.target = f.in("target");
  in.vid = f.in("vid");
  in.eps_dstep = level_inputs(f, "eps_dstep_l", L);
  in.eps_gstep = level_inputs(f, "eps_gstep_l", L);
  in.eps_rand = level_inputs(f, "eps_rand_l", L);
  in.randperm = f.in("randperm");
  train::StepOptions so;
  so.epoch = f.config.value("epoch", int64_t(11));
  so.capture_d_grads = true;
  so.keep_outputs = true;
  train::StepResult res = train::train_step(model, opt, in, so);

  // Returned dict and terms.
  for (const auto& name : train::loss_term_names()) {
    std::string key = "ret." + name;
    if (!f.has("out." + key)) continue;
    auto it = res.ret.find(name);
    r.check_true(key + " present", it != res.ret.end(), it == res.ret.end() ? "not reported" : "");
    if (it != res.ret.end()) r.check_out(f, key, torch::tensor(it->second, torch::kFloat64));
  }
  r.check_out(f, "term.huber_loss", res.huber);
  r.check_out(f, "term.kld", res.kld);
  r.check_out(f, "term.div_reg", res.div_reg);
  r.check_out(f, "term.gen_error", res.gen_error);
  r.check_out(f, "term.dis_error", res.dis_error);
  r.check_out(f, "term.text_high_contrastive", res.c_pos);
  r.check_out(f, "term.text_low_contrastive", res.c_neg);
  r.check_out(f, "term.physical_loss", res.phy);
  r.check_out(f, "term.loss", res.total);
  r.check_out(f, "term.pose_l1", res.pose_l1);
  r.check_out(f, "term.z_l1", res.z_l1);
  r.check_out(f, "term.rand_vids", res.rand_vids);

  // Forward intermediates.
  r.check_out(f, "audio.weight", res.audio.weight);
  r.check_out(f, "audio.feat_low", res.audio.low);
  r.check_out(f, "audio.feat_mid", res.audio.mid);
  r.check_out(f, "audio.feat_high", res.audio.high);
  for (int k = 0; k < L && k < int(res.audio.blend.size()); ++k)
    r.check_out(f, "audio.blend_" + std::to_string(k), res.audio.blend[size_t(k)]);
  r.check_out(f, "text_feat", res.text_feat);
  for (int k = 0; k < L; ++k) {
    std::string l = std::to_string(k + 1);
    r.check_out(f, "dstep.out_l" + l, res.dstep.out.at(size_t(k)));
    r.check_out(f, "gstep.out_l" + l, res.gstep.out.at(size_t(k)));
    r.check_out(f, "gstep.z_l" + l, res.gstep.z.at(size_t(k)));
    r.check_out(f, "gstep.mu_l" + l, res.gstep.mu.at(size_t(k)));
    r.check_out(f, "gstep.logvar_l" + l, res.gstep.logvar.at(size_t(k)));
    r.check_out(f, "rand.out_l" + l, res.rand.out.at(size_t(k)));
    r.check_out(f, "rand.z_l" + l, res.rand.z.at(size_t(k)));
  }
  r.check_out(f, "dstep.dis_real", res.dis_real);
  r.check_out(f, "dstep.dis_fake", res.dis_fake_dstep);
  r.check_out(f, "gstep.dis_fake", res.dis_fake_gstep);

  // Gradients (what the optimizers saw), D-step gradients, parameters after the steps.
  std::map<std::string, torch::Tensor> params, buffers;
  for (const auto& p : model->named_parameters()) params[p.key()] = p.value();
  for (const auto& b : model->named_buffers()) buffers[b.key()] = b.value();
  nlohmann::json extra = f.meta_json("extra_meta");
  nlohmann::json gates = f.meta_json("adam_gates");
  if (!gates.is_object() && extra.is_object() && extra.contains("adam_gates")) gates = extra["adam_gates"];
  const double lr_g = cfg.learning_rate, lr_d = cfg.learning_rate * cfg.discriminator_lr_weight;
  for (const auto& [key, t] : f.file.tensors) {
    auto starts = [&](const char* p) { return key.rfind(p, 0) == 0; };
    if (starts("out.grad.")) {
      std::string name = key.substr(9);
      auto it = params.find(name);
      r.check_true("grad." + name + " exists", it != params.end() && it->second.grad().defined());
      if (it != params.end() && it->second.grad().defined()) r.check_out(f, key.substr(4), it->second.grad());
    } else if (starts("out.dgrad.")) {
      std::string name = key.substr(10);
      auto it = res.d_grads.find(name);
      r.check_true("dgrad." + name + " exists", it != res.d_grads.end());
      if (it != res.d_grads.end()) r.check_out(f, key.substr(4), it->second);
    } else if (starts("out.after.") || starts("out.dafter.")) {
      bool d = starts("out.dafter.");
      std::string name = key.substr(d ? 11 : 10);
      auto it = params.find(name);
      r.check_true(key.substr(4) + " exists", it != params.end());
      if (it == params.end()) continue;
      std::string gkey = (d ? "out.dgrad." : "out.grad.") + name;
      double gate = gates.is_object() && gates.contains(key) ? gates[key].get<double>() : 0.0;
      if (f.has(gkey))
        check_adam(r, f, key, it->second, f.file.at(gkey), gate, d ? lr_d : lr_g);
      else
        r.check_out(f, key.substr(4), it->second);
    } else if (starts("out.state.")) {
      std::string name = key.substr(10);
      auto it = buffers.find(name);
      r.check_true(key.substr(4) + " exists", it != buffers.end());
      if (it != buffers.end()) r.check_out(f, key.substr(4), it->second);
    }
  }

  // Gradient norms of every parameter, per module, in the published named_parameters() order.
  nlohmann::json names = f.meta_json("gradnorm_names");
  if (names.is_object()) {
    for (auto it = names.begin(); it != names.end(); ++it) {
      const std::string mod = it.key();
      std::vector<double> norms;
      bool ok = true;
      for (const auto& pn : it.value()) {
        std::string full = mod + "." + pn.get<std::string>();
        torch::Tensor g;
        if (mod == "dis") {
          auto dg = res.d_grads.find(full);
          if (dg != res.d_grads.end()) g = dg->second;
        } else if (params.count(full)) {
          g = params[full].grad();
        }
        if (!g.defined()) {
          ok = false;
          r.check_true("gradnorm." + mod + " " + full, false, "no gradient");
          break;
        }
        norms.push_back(g.to(torch::kFloat64).norm().item<double>());
      }
      if (ok && f.has("out.gradnorm." + mod)) r.check_out(f, "gradnorm." + mod, torch::tensor(norms, torch::kFloat64));
    }
  }
}

}  // namespace ha2g::parity
