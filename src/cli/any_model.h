// A model file of either kind (HA2G or a baseline) for the commands that evaluate any of them
// (`ha2g evaluate`, `ha2g compare`, `ha2g study`): loaded by what its metadata says, evaluated with its own call.
#pragma once
#include <filesystem>
#include <set>
#include <string>

#include "common/error.h"
#include "eval/evaluator.h"
#include "modelfile/model_file.h"

namespace ha2g::cli {

struct AnyModel {
  bool baseline = false;
  LoadedModel ha2g;
  LoadedBaseline base;
  const ModelConfig& config() const { return baseline ? base.config : ha2g.config; }
  const ModelFileInfo& info() const { return baseline ? base.info : ha2g.info; }
  eval::EvalReport evaluate(const FeatureNet& ae, std::shared_ptr<const data::Dataset> ds, const eval::EvalOptions& o) {
    return baseline ? eval::evaluate(base.model, ae, std::move(ds), base.info.words, o)
                    : eval::evaluate(ha2g.model, ae, std::move(ds), ha2g.info.words, o);
  }
};

inline AnyModel load_any_model(const std::string& path, torch::Device dev) {
  AnyModel m;
  m.baseline = model_file_kind(path) != ModelKind::kHierarchy;
  if (m.baseline)
    m.base = load_baseline_file(path, dev);
  else
    m.ha2g = load_model_file(path, dev);
  return m;
}

// A --models entry, "LABEL=FILE" or FILE: the file.
inline std::string model_spec_path(const std::string& spec) {
  const auto eq = spec.find('=');
  return eq == std::string::npos ? spec : spec.substr(eq + 1);
}
// Its method label: LABEL, or the kind's name (a second of that name gets the file's stem added). Error on
// two methods with one label; `labels` collects those given so far.
inline std::string model_spec_label(const std::string& spec, ModelKind kind, std::set<std::string>& labels) {
  const auto eq = spec.find('=');
  std::string label = eq == std::string::npos ? method_name(kind) : spec.substr(0, eq);
  if (labels.count(label)) label += " (" + std::filesystem::path(model_spec_path(spec)).stem().string() + ")";
  require(!labels.count(label), "--models", "two methods named '" + label + "'");
  labels.insert(label);
  return label;
}

}  // namespace ha2g::cli
