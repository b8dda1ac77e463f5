// Shared checks of stored training outputs (see train_checks.h).
#include "parity/train_checks.h"

namespace ha2g::parity {

void check_adam(Report& r, const Fixture& f, const std::string& key, const torch::Tensor& got,
                const torch::Tensor& grad_ref, double gate, double lr) {
  const torch::Tensor& exp = f.out(key.substr(4));
  double tol = f.tol(key, 2.5e-6);
  std::string name = key.substr(4);  // drop "out."
  if (got.sizes() != exp.sizes() || grad_ref.sizes() != exp.sizes()) {
    r.check(name, got, exp, tol);
    return;
  }
  auto big = grad_ref.abs() > gate;
  auto g = got.detach().cpu().to(torch::kFloat64), e = exp.to(torch::kFloat64);
  r.check(name + " [|grad|>gate]", g.masked_select(big), e.masked_select(big), tol);
  if ((~big).any().item<bool>())
    r.check(name + " [small grad]", g.masked_select(~big), e.masked_select(~big), 2 * lr + tol);
}

void check_module_step(const Fixture& f, Report& r, const std::string& prefix, const std::string& m,
                       torch::nn::Module& module, const std::map<std::string, torch::Tensor>* grads) {
  nlohmann::json extra = f.meta_json("extra_meta");
  nlohmann::json gates = extra.is_object() && extra.contains("adam_gates") ? extra["adam_gates"] : nlohmann::json::object();
  double lr = 0;
  if (extra.is_object() && extra.contains("adam_lr") && extra["adam_lr"].contains(m)) lr = extra["adam_lr"][m].get<double>();
  const std::string gp = prefix + "grad." + m + ".", ap = prefix + "after." + m + ".", sp = prefix + "state." + m + ".";
  bool any_grad = false;
  for (const auto& [k, t] : f.file.tensors)
    if (k.rfind(gp, 0) == 0) any_grad = true;
  const auto w = f.module_weights(m);
  for (const auto& p : module.named_parameters()) {
    const std::string name = p.key();
    torch::Tensor g;
    if (grads) {
      auto it = grads->find(name);
      if (it != grads->end()) g = it->second;
    } else {
      g = p.value().grad();
    }
    if (!any_grad) continue;
    if (f.has(gp + name)) {
      r.check_true(gp.substr(4) + name + " exists", g.defined(), g.defined() ? "" : "no gradient");
      if (g.defined()) r.check_out(f, gp.substr(4) + name, g);
      if (f.has(ap + name)) {
        double gate = gates.contains(ap + name) ? gates[ap + name].get<double>() : 0.0;
        check_adam(r, f, ap + name, p.value(), f.out(gp.substr(4) + name), gate, lr);
      }
    } else {
      // The published optimizer saw no gradient: the parameter must be untouched.
      r.check_true(gp.substr(4) + name + " absent", !g.defined(), g.defined() ? "gradient where the fixture has none" : "");
      auto it = w.find(name);
      if (it != w.end()) r.check(ap.substr(4) + name + " (unchanged)", p.value(), it->second, 0.0);
    }
  }
  for (const auto& b : module.named_buffers()) {
    if (!f.has(sp + b.key())) continue;
    r.check_out(f, sp.substr(4) + b.key(), b.value());
  }
}

void disable_dropout(torch::nn::Module& m) {
  for (auto& mod : m.modules(/*include_self=*/true)) {
    if (auto* d = mod->as<torch::nn::Dropout>()) d->options.p(0.0);
    if (auto* g = mod->as<torch::nn::GRU>()) {
      g->options.dropout(0.0);
      g->options_base.dropout(0.0);
    }
  }
}

}  // namespace ha2g::parity
