// Pieces of the training loop shared by HA2G (trainer.cpp) and the baselines (train_baseline.cpp): the run
// folder and its resume rules, the loaders, the config checked against the data, the metrics file.
#pragma once
#include <nlohmann/json.hpp>

#include <chrono>
#include <memory>
#include <string>

#include "data/loader.h"
#include "data/store.h"
#include "model/config.h"
#include "train/trainer.h"

namespace ha2g::train::detail {

std::string fmt(double v, int prec = 4);
// JSON numbers must be finite; NaN/inf become null so every line stays parseable.
nlohmann::json num(double v);
double seconds_since(std::chrono::steady_clock::time_point t);

// Fills the dataset-dependent sizes (n_words, n_speakers) and checks the config against the dataset.
ModelConfig finalize_config(ModelConfig cfg, const data::Dataset& ds, const std::string& where);

struct RunPaths {
  std::string last, best, metrics;
  bool have_state = false;  // a resume state (last, or the previous one it replaced) is there
};
// Error when --data or --out is empty.
void require_paths(const TrainOptions& o);
// Creates out_dir (when `create`: data-parallel ranks other than 0 write nothing); Error when resuming
// without a run there, or starting over one. Crash safety: a killed run leaves its last complete state
// (atomic writes) and at most hidden temporaries, removed here (when `create`); a run killed before its
// first state was saved resumes from epoch 0.
RunPaths prepare_run_dir(const TrainOptions& o, bool create = true);
// Keeps the metrics lines of epochs before next_epoch when resuming (else empties the file); writes config.yml.
void start_metrics(const TrainOptions& o, const RunPaths& p, int64_t next_epoch, const ModelConfig& cfg);
void append_line(const std::string& path, const nlohmann::json& j);

// The training loader (shuffled, drop_last) and the validation loader (the val split, or the training windows
// when it has fewer than 2, in one batch of at most batch_size). Data-parallel (world > 1): this rank's share
// of every global batch of batch_size × world windows, and of the validation windows.
struct Loaders {
  std::unique_ptr<data::Loader> train, val;
};
Loaders make_loaders(const std::shared_ptr<const data::Dataset>& ds, const ModelConfig& cfg, const TrainOptions& o,
                     uint64_t seed, int rank = 0, int world = 1);

// The one-line per-epoch log.
void log_epoch(const TrainOptions& o, const EpochMetrics& m);

}  // namespace ha2g::train::detail
