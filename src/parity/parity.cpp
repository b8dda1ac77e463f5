// Parity harness core: fixture loading (weights_from merge), comparisons and the report.
#include "parity/parity.h"

#include "parity/checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/error.h"

namespace ha2g::parity {
namespace fs = std::filesystem;

nlohmann::json Fixture::meta_json(const std::string& key) const {
  auto it = file.metadata.find(key);
  if (it == file.metadata.end() || it->second.empty()) return nullptr;
  try {
    return nlohmann::json::parse(it->second);
  } catch (...) {
    return it->second;  // plain string
  }
}

std::map<std::string, torch::Tensor> Fixture::module_weights(const std::string& module) const {
  std::map<std::string, torch::Tensor> out;
  const std::string prefix = "w." + module + ".";
  for (const auto& [k, v] : weights)
    if (k.rfind(prefix, 0) == 0) out[k.substr(prefix.size())] = v;
  return out;
}

double Fixture::tol(const std::string& out_key, double def) const {
  if (tolerances.is_object() && tolerances.contains(out_key) && tolerances[out_key].is_number())
    return tolerances[out_key].get<double>();
  return def;
}

Fixture load_fixture(const std::string& path) {
  Fixture f;
  f.path = path;
  f.file = load_safetensors(path);
  f.kind = f.file.meta("fixture");
  f.config = f.meta_json("config");
  if (!f.config.is_object()) f.config = nlohmann::json::object();
  f.tolerances = f.meta_json("tolerances");
  nlohmann::json from = f.meta_json("weights_from");
  if (from.is_array()) {
    for (const auto& name : from) {
      std::string p = (fs::path(path).parent_path() / name.get<std::string>()).string();
      TensorFile other = load_safetensors(p);
      for (auto& [k, v] : other.tensors)
        if (k.rfind("w.", 0) == 0) f.weights[k] = v;
    }
  }
  for (auto& [k, v] : f.file.tensors)
    if (k.rfind("w.", 0) == 0) f.weights[k] = v;
  return f;
}

void Report::check(const std::string& output, const torch::Tensor& got0, const torch::Tensor& exp0, double tol) {
  Line l{fixture_, output, 0, tol, false, ""};
  torch::Tensor got = got0.detach().to(torch::kCPU), exp = exp0.detach().to(torch::kCPU);
  if (got.sizes() != exp.sizes()) {
    l.note = "shape " + shape_str(got.sizes().vec()) + " vs expected " + shape_str(exp.sizes().vec());
    l.max_abs = INFINITY;
  } else if (got.numel() == 0) {
    l.pass = true;
  } else {
    auto d = (got.to(torch::kFloat64) - exp.to(torch::kFloat64)).abs();
    // NaN where both are NaN counts as equal; NaN on one side only is a failure.
    auto both_nan = got.to(torch::kFloat64).isnan() & exp.to(torch::kFloat64).isnan();
    d = torch::where(both_nan, torch::zeros_like(d), d);
    d = torch::where(d.isnan(), torch::full_like(d, INFINITY), d);
    l.max_abs = d.max().item<double>();
    l.pass = l.max_abs <= tol;
  }
  lines_.push_back(l);
}

void Report::check_rel(const std::string& output, const torch::Tensor& got0, const torch::Tensor& exp0, double rel,
                       double floor) {
  Line l{fixture_, output, 0, rel, false, "relative"};
  torch::Tensor got = got0.detach().to(torch::kCPU).to(torch::kFloat64), exp = exp0.detach().to(torch::kCPU).to(torch::kFloat64);
  if (got.sizes() != exp.sizes()) {
    l.note = "shape " + shape_str(got.sizes().vec()) + " vs expected " + shape_str(exp.sizes().vec());
    l.max_abs = INFINITY;
  } else {
    auto mask = exp.abs() > floor;
    auto r = ((got - exp).abs() / exp.abs().clamp_min(1e-300)).masked_select(mask);
    l.max_abs = r.numel() ? r.max().item<double>() : 0.0;
    if (std::isnan(l.max_abs)) l.max_abs = INFINITY;
    l.pass = l.max_abs <= rel;
  }
  lines_.push_back(l);
}

void Report::check_out(const Fixture& f, const std::string& name, const torch::Tensor& got, double def) {
  if (!f.has("out." + name)) return;
  check(name, got, f.out(name), f.tol("out." + name, def));
}

void Report::check_true(const std::string& output, bool ok, const std::string& note) {
  lines_.push_back({fixture_, output, ok ? 0.0 : 1.0, 0, ok, note});
}

void Report::skip(const std::string& kind) { lines_.push_back({fixture_, "-", 0, 0, false, "SKIP " + kind}); }

void Report::error(const std::string& message) { lines_.push_back({fixture_, "-", INFINITY, 0, false, "ERROR " + message}); }

int Report::failures() const {
  int n = 0;
  for (const auto& l : lines_)
    if (!l.pass && l.note.rfind("SKIP", 0) != 0) ++n;
  return n;
}

int Report::skips() const {
  int n = 0;
  for (const auto& l : lines_)
    if (l.note.rfind("SKIP", 0) == 0) ++n;
  return n;
}

std::vector<std::string> collect_fixture_files(const std::vector<std::string>& paths) {
  std::vector<std::string> files;
  for (const auto& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> found;
      for (auto it = fs::recursive_directory_iterator(p, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
        if (it->is_regular_file() && it->path().extension() == ".safetensors") found.push_back(it->path().string());
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(p, ec)) {
      files.push_back(p);
    } else {
      fail(p, "no such file or directory");
    }
  }
  return files;
}

static void print_line(const Line& l) {
  if (l.note.rfind("SKIP", 0) == 0) {
    std::printf("%-44s %-40s %s\n", l.fixture.c_str(), "-", l.note.c_str());
  } else {
    std::printf("%-44s %-40s %11.3e %9.2e %s%s%s\n", l.fixture.c_str(), l.output.c_str(), l.max_abs, l.tol,
                l.pass ? "PASS" : "FAIL", l.note.empty() ? "" : "  ", l.note.c_str());
  }
}

std::vector<Line> run_all(const std::vector<std::string>& paths, bool print, bool verbose) {
  (void)verbose;
  std::vector<Line> all;
  for (const auto& file : collect_fixture_files(paths)) {
    std::string label = fs::path(file).filename().string();
    std::string parent = fs::path(file).parent_path().filename().string();
    if (parent == "audio") label = "audio/" + label;
    Report r(label);
    try {
      Fixture f = load_fixture(file);
      if (f.kind.empty()) {
        r.skip("(no fixture kind)");
      } else if (CheckFn fn = find_checker(f.kind)) {
        fn(f, r);
        // Every expected output must have been compared: one the checker never read is reported (a SKIP,
        // a failure under --strict) instead of passing silently.
        if (r.failures() == 0)
          for (const auto& [k, v] : f.file.tensors)
            if (k.rfind("out.", 0) == 0 && !f.read_outputs.count(k)) r.skip("unchecked output " + k);
      } else {
        r.skip(f.kind);
      }
    } catch (const std::exception& e) {
      r.error(e.what());
    }
    for (const auto& l : r.lines()) {
      if (print) print_line(l);
      all.push_back(l);
    }
    if (print) std::fflush(stdout);
  }
  return all;
}

ModelConfig fixture_model_config(const Fixture& f) {
  const nlohmann::json& c = f.config;
  const nlohmann::json ours = config_to_json(ModelConfig{});
  nlohmann::json j = nlohmann::json::object();
  for (auto it = c.begin(); it != c.end(); ++it)
    if (ours.contains(it.key()) && it.key() != "quirks" && it.key() != "n_levels") j[it.key()] = it.value();
  if (c.contains("word_embed_size")) j["wordembed_dim"] = c["word_embed_size"];
  if (c.contains("spectrogram_window")) j["spec_frames"] = c["spectrogram_window"];
  if (c.contains("adam_betas") && c["adam_betas"].is_array() && c["adam_betas"].size() == 2) {
    j["adam_beta1"] = c["adam_betas"][0];
    j["adam_beta2"] = c["adam_betas"][1];
  }
  if (c.contains("discriminator_lr") && c["discriminator_lr"].is_number()) {
    const double lr = j.contains("learning_rate") ? j["learning_rate"].get<double>() : ModelConfig{}.learning_rate;
    j["discriminator_lr_weight"] = c["discriminator_lr"].get<double>() / lr;
  }
  ModelConfig cfg = config_from_json(j, f.path + " (config)");
  resolve_config(cfg);
  return cfg;
}

}  // namespace ha2g::parity
