// Training-state files (see checkpoint.h). Adam moments are keyed by parameter name on disk and by tensor
// identity in LibTorch's optimizer state map; this file translates between the two.
#include "train/checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>

#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <set>

#include "common/atomic_file.h"
#include "common/error.h"
#include "io/safetensors.h"
#include "model/weights.h"

namespace ha2g::train {
namespace fs = std::filesystem;
namespace {

std::string state_key(const torch::Tensor& p) { return c10::guts::to_string(p.unsafeGetTensorImpl()); }

// (name, parameter) for every parameter an optimizer holds, named through its modules.
std::vector<std::pair<std::string, torch::Tensor>> optimizer_params(const NamedOptimizer& o) {
  std::vector<std::pair<std::string, torch::Tensor>> v;
  for (const auto& p : o.module->named_parameters()) v.emplace_back(p.key(), p.value());
  for (size_t i = 0; i < o.extra_modules.size(); ++i)
    for (const auto& p : o.extra_modules[i]->named_parameters())
      v.emplace_back("extra" + std::to_string(i) + "." + p.key(), p.value());
  return v;
}

}  // namespace

void save_train_state(const std::string& path, torch::nn::Module& model, const std::vector<NamedOptimizer>& opts,
                      const TrainState& st) {
  std::map<std::string, torch::Tensor> t;
  for (const auto& [k, v] : state_dict(model)) t["model." + k] = v;
  nlohmann::json opt_meta = nlohmann::json::object();
  for (const auto& o : opts) {
    require(o.optimizer && o.module, path, "optimizer " + o.name + " has no module");
    auto& state = o.optimizer->state();
    for (const auto& [name, p] : optimizer_params(o)) {
      auto it = state.find(state_key(p));
      if (it == state.end()) continue;  // never stepped (e.g. the discriminator during warm-up)
      auto& s = static_cast<torch::optim::AdamParamState&>(*it->second);
      const std::string base = "opt." + o.name + "." + name;
      t[base + ".exp_avg"] = s.exp_avg().detach();
      t[base + ".exp_avg_sq"] = s.exp_avg_sq().detach();
      t[base + ".step"] = torch::tensor(s.step(), torch::kInt64);
      if (s.max_exp_avg_sq().defined()) t[base + ".max_exp_avg_sq"] = s.max_exp_avg_sq().detach();
    }
    auto& g = static_cast<torch::optim::AdamOptions&>(o.optimizer->param_groups().at(0).options());
    opt_meta[o.name] = {{"lr", g.lr()}};
  }
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    t["rng.cpu"] = gen.get_state().clone();
  }
  for (const auto& p : model.parameters()) {
    if (p.is_cuda()) t["rng.cuda"] = at::globalContext().defaultGenerator(p.device()).get_state().clone();
    break;
  }
  for (const auto& [k, v] : st.tensors) t["state." + k] = v.detach().to(torch::kCPU).contiguous();
  std::map<std::string, std::string> meta;
  meta["format"] = kTrainStateFormat;
  meta["version"] = std::to_string(kTrainStateVersion);
  meta["next_epoch"] = std::to_string(st.next_epoch);
  nlohmann::json s = {{"next_epoch", st.next_epoch},
                      {"best_metric", st.best_metric},
                      {"best_epoch", st.best_epoch},
                      {"best_metric_name", st.best_metric_name},
                      {"next_batch", st.next_batch},
                      {"next_window", st.next_window},
                      {"global_step", st.global_step},
                      {"optimizers", opt_meta},
                      {"extra", st.extra}};
  meta["state"] = s.dump();
  // Keep the state being replaced: link it to the ".prev" name (a new link renamed over the old one, so
  // the previous copy is never missing either), then write the new one atomically with its digest.
  if (::access(path.c_str(), F_OK) == 0) {
    const std::string prev = previous_state_path(path);
    const std::string tmp = temp_path_for(prev);
    ::unlink(tmp.c_str());
    if (::link(path.c_str(), tmp.c_str()) == 0) {
      rename_atomic(tmp, prev);
      // rename() of two links to one file is a no-op that leaves `tmp`: after a kill between the link and
      // the new save, ".prev" and `path` are the same file (found by the kill test).
      ::unlink(tmp.c_str());
    } else
      ::unlink(tmp.c_str());  // no hard links on this filesystem: only the newest state is kept
  }
  save_safetensors(path, t, meta, /*digest=*/true);
}

std::string previous_state_path(const std::string& path) {
  fs::path p(path);
  return (p.parent_path() / (p.stem().string() + ".prev" + p.extension().string())).string();
}

TrainState resume_train_state(const std::string& path, torch::nn::Module& model, const std::vector<NamedOptimizer>& opts,
                              std::string* used, std::vector<std::string>* notes) {
  std::vector<std::string> why;
  for (const std::string& p : {path, previous_state_path(path)}) {
    if (::access(p.c_str(), F_OK) != 0) {
      why.push_back(p + ": missing");
      continue;
    }
    try {
      TrainState st = load_train_state(p, model, opts);
      if (used) *used = p;
      if (notes) *notes = why;
      return st;
    } catch (const Error& e) {
      why.push_back(e.what());
    }
  }
  std::string all;
  for (const auto& w : why) all += (all.empty() ? "" : "; ") + w;
  fail(path, "no usable training state to resume from (" + all + ")");
}

TrainState load_train_state(const std::string& path, torch::nn::Module& model, const std::vector<NamedOptimizer>& opts,
                            bool restore_rng) {
  TensorFile f = load_safetensors(path);
  require(f.meta("format") == kTrainStateFormat, path,
          "not a training-state file (format \"" + f.meta("format") + "\", expected " + kTrainStateFormat + ")");
  require(f.meta("version") == std::to_string(kTrainStateVersion), path,
          "unsupported training-state version " + f.meta("version"));
  nlohmann::json s;
  try {
    s = nlohmann::json::parse(f.meta("state"));
  } catch (const std::exception& e) {
    fail(path, std::string("bad state metadata: ") + e.what());
  }
  TrainState st;
  try {
    st.next_epoch = s.at("next_epoch").get<int64_t>();
    st.best_metric = s.at("best_metric").get<double>();
    st.best_epoch = s.at("best_epoch").get<int64_t>();
    st.best_metric_name = s.value("best_metric_name", std::string("val_loss"));
    st.extra = s.value("extra", nlohmann::json::object());
    st.next_batch = s.value("next_batch", int64_t(0));
    st.next_window = s.value("next_window", int64_t(0));
    st.global_step = s.value("global_step", int64_t(0));
  } catch (const std::exception& e) {
    fail(path, std::string("bad state metadata: ") + e.what());
  }
  require(st.next_epoch >= 0 && st.next_batch >= 0 && st.next_window >= 0 && st.global_step >= 0, path,
          "negative epoch or position in the training state");
  for (const auto& [k, v] : f.tensors)
    if (k.rfind("state.", 0) == 0) st.tensors[k.substr(6)] = v;

  StateDict sd;
  for (const auto& [k, v] : f.tensors)
    if (k.rfind("model.", 0) == 0) sd[k.substr(6)] = v;
  load_state_dict(model, sd, path);  // strict: names, shapes, finiteness

  torch::Device dev = torch::kCPU;
  for (const auto& p : model.parameters()) {
    dev = p.device();
    break;
  }
  // Validate every optimizer tensor before touching any optimizer.
  std::set<std::string> expected;
  struct Pending {
    torch::optim::Adam* opt;
    std::string key;
    std::unique_ptr<torch::optim::AdamParamState> state;
  };
  std::vector<Pending> pending;
  for (const auto& o : opts) {
    for (const auto& [name, p] : optimizer_params(o)) {
      const std::string base = "opt." + o.name + "." + name;
      if (!f.has(base + ".exp_avg")) continue;  // that parameter had no state yet
      for (const char* part : {".exp_avg", ".exp_avg_sq", ".step"}) {
        require(f.has(base + part), path, "missing tensor " + base + part);
        expected.insert(base + part);
      }
      const auto& m = f.at(base + ".exp_avg");
      const auto& v = f.at(base + ".exp_avg_sq");
      require(m.sizes() == p.sizes() && v.sizes() == p.sizes(), path,
              "optimizer state " + base + " has shape " + shape_str(m.sizes().vec()) + ", parameter " +
                  shape_str(p.sizes().vec()));
      const auto& stp = f.at(base + ".step");
      require(stp.numel() == 1 && stp.scalar_type() == torch::kInt64 && stp.item<int64_t>() >= 0, path,
              "bad step count " + base + ".step");
      auto ps = std::make_unique<torch::optim::AdamParamState>();
      ps->step(stp.item<int64_t>());
      ps->exp_avg(m.to(dev, p.scalar_type()).clone());
      ps->exp_avg_sq(v.to(dev, p.scalar_type()).clone());
      if (f.has(base + ".max_exp_avg_sq")) {
        expected.insert(base + ".max_exp_avg_sq");
        ps->max_exp_avg_sq(f.at(base + ".max_exp_avg_sq").to(dev, p.scalar_type()).clone());
      }
      pending.push_back({o.optimizer, state_key(p), std::move(ps)});
    }
  }
  for (const auto& [k, v] : f.tensors)
    if (k.rfind("opt.", 0) == 0) require(expected.count(k) != 0, path, "unexpected optimizer tensor " + k);
  for (const auto& o : opts) o.optimizer->state().clear();
  for (auto& p : pending) p.opt->state()[p.key] = std::move(p.state);

  if (restore_rng && f.has("rng.cpu")) {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    try {
      gen.set_state(f.at("rng.cpu"));
    } catch (const std::exception& e) {
      fail(path, "bad random generator state");
    }
  }
  if (restore_rng && f.has("rng.cuda") && dev.is_cuda()) {
    try {
      at::Generator g = at::globalContext().defaultGenerator(dev);  // a handle to the device's generator
      g.set_state(f.at("rng.cuda"));
    } catch (const std::exception& e) {
      fail(path, "bad CUDA random generator state");
    }
  }
  return st;
}

}  // namespace ha2g::train
