// Parity harness core: fixture loading (weights_from merge), comparisons and the report.
#include "parity/parity.h"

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

}  // namespace ha2g::parity
