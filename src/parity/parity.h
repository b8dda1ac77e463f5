// Parity harness: runs our implementation on fixtures produced by the published Python code and compares.
// A fixture is a safetensors file with in.* / out.* / w.* tensors and "__metadata__" whose "fixture" key
// names its kind; each kind has one checker function (registry.cpp).
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <map>
#include <set>
#include <string>
#include <vector>

#include "io/safetensors.h"

namespace ha2g::parity {

struct Fixture {
  std::string path;                             // the fixture file
  std::string kind;                             // metadata "fixture"
  TensorFile file;                              // its own tensors and metadata
  std::map<std::string, torch::Tensor> weights; // "w.*" merged: weights_from files in order, then own
  nlohmann::json config;                        // metadata "config" (object, may be empty)
  nlohmann::json tolerances;                    // metadata "tolerances" (object, may be empty)

  const torch::Tensor& in(const std::string& name) const { return file.at("in." + name); }
  // Expected output "out.<name>"; every output read is remembered, so the harness can report the ones no
  // checker looked at.
  const torch::Tensor& out(const std::string& name) const {
    read_outputs.insert("out." + name);
    return file.at("out." + name);
  }
  // Expected tensor by full key (any prefix: "out.", "alt_v092.", ...), remembered like out().
  const torch::Tensor& expected(const std::string& key) const {
    read_outputs.insert(key);
    return file.at(key);
  }
  mutable std::set<std::string> read_outputs;
  bool has(const std::string& name) const { return file.has(name); }
  // Weights with prefix "w.<module>." stripped to published state-dict names.
  std::map<std::string, torch::Tensor> module_weights(const std::string& module) const;
  // Stored tolerance for an output name (full key "out.x"), or `def`.
  double tol(const std::string& out_key, double def = 1e-4) const;
  nlohmann::json meta_json(const std::string& key) const;  // parsed JSON metadata value (null if absent)
};

Fixture load_fixture(const std::string& path);

struct Line {
  std::string fixture, output;
  double max_abs = 0, tol = 0;
  bool pass = false;
  std::string note;  // e.g. "relative", "SKIP <kind>", an error
};

class Report {
 public:
  explicit Report(std::string fixture) : fixture_(std::move(fixture)) {}
  // Compares with max |got − expected| ≤ tol (shapes must match; integer tensors exactly when tol = 0).
  void check(const std::string& output, const torch::Tensor& got, const torch::Tensor& expected, double tol);
  // Relative comparison |got − exp| ≤ rel·|exp| where |exp| > floor (elements below floor ignored).
  void check_rel(const std::string& output, const torch::Tensor& got, const torch::Tensor& expected, double rel,
                 double floor);
  // Uses the fixture's stored tolerance for "out.<name>" (or def) against fixture.out(name). An output the
  // fixture does not hold is not checked (fixtures of other variants hold other outputs).
  void check_out(const Fixture& f, const std::string& name, const torch::Tensor& got, double def = 1e-4);
  // A boolean check with a message (e.g. vocabulary equality).
  void check_true(const std::string& output, bool ok, const std::string& note = "");
  void skip(const std::string& kind);
  void error(const std::string& message);
  const std::vector<Line>& lines() const { return lines_; }
  int failures() const;
  int skips() const;

 private:
  std::string fixture_;
  std::vector<Line> lines_;
};

// Checker of one fixture kind.
using CheckFn = void (*)(const Fixture&, Report&);
// The checker for `kind`, or nullptr when unsupported.
CheckFn find_checker(const std::string& kind);
std::vector<std::string> supported_kinds();

// Expands files/folders (recursively, *.safetensors) in sorted order.
std::vector<std::string> collect_fixture_files(const std::vector<std::string>& paths);

// Runs every fixture; prints one line per output to stdout (or nowhere when print=false).
// Returns the merged report lines.
std::vector<Line> run_all(const std::vector<std::string>& paths, bool print, bool verbose = false);

}  // namespace ha2g::parity
