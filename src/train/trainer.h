// The training loops: HA2G (`ha2g train`: published schedule, validation before each epoch, best and
// periodic checkpoints, resume, metrics.jsonl) and the motion autoencoder used for FGD (`ha2g train-ae`).
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "model/config.h"
#include "train/distributed.h"

namespace ha2g::train {

struct TrainOptions {
  ModelConfig config;              // already loaded (load_model_config) and overridden
  std::string config_source = "";  // where it came from (recorded in the model files)
  std::string data_dir;            // built dataset (data/store.h)
  std::string out_dir;             // checkpoints, metrics.jsonl
  std::string device = "cpu";      // cpu | cuda | cuda:N
  bool resume = false;             // continue from <out>/last.safetensors (Error when absent)
  int64_t seed = -1;               // -1 = config random_seed, or 0 when that is -1 too
  int64_t epochs = -1;             // -1 = config epochs
  std::string ae_path;             // FGD feature network file (either kind); empty = validation loss only
  int64_t limit_train = 0;         // use only the first N training / validation windows (0 = all)
  int64_t limit_val = 0;
  int workers = -1;                // loader threads (-1 = config loader_workers)
  bool progress = true;            // progress bar on stderr
  bool quiet = false;              // no per-epoch log lines
  int64_t save_every = 0;          // also save the resume state every N iterations (0 = at epoch ends only)
  // Data-parallel settings, used when the environment names a launch (torchrun, srun, --nproc-per-node).
  dist::DataParallelOptions dist;
};

struct EpochMetrics {
  int64_t epoch = 0;
  double train_loss = 0;           // mean total generator loss over the epoch's iterations
  double val_loss = 0;             // validation L1 (published evaluate_testset) before the epoch
  double val_huber = 0;            // validation reconstruction (Σ levels smooth-L1) before the epoch
  double val_fgd = -1;             // FGD before the epoch (-1 when no autoencoder)
  std::map<std::string, double> terms;  // mean of each published ret-dict term over the epoch
  double seconds = 0;
};

struct TrainSummary {
  int64_t epochs_run = 0, first_epoch = 0, last_epoch = -1;
  double best_metric = 0;
  int64_t best_epoch = -1;
  std::string best_metric_name;
  double first_val_loss = 0, final_val_loss = 0, final_val_fgd = -1;
  double seconds = 0;
  std::string best_path, last_path;
  std::vector<EpochMetrics> epochs;
  int rank = 0, world_size = 1;  // data-parallel: this process's rank (only rank 0 prints the summary)
  std::string line() const;  // the one-line summary printed at the end
};

// Runs (or resumes) training, data-parallel when the environment names a launch (rank 0 writes, all ranks
// train; batch_size is per process; docs/training.md). Files in out_dir: last.safetensors (resume state), best.safetensors and
// checkpoint_NNN.safetensors (model files, infer/model_file.h), metrics.jsonl (one JSON object per epoch
// plus a final {"final": ...} object), config.yml (the effective config). Error on bad input.
TrainSummary run_training(const TrainOptions& opt);

struct AeTrainOptions {
  AeConfig config;                 // network and training settings (YAML, configs/fgd_ae_*.yml)
  std::string config_source = "";  // the YAML it came from; empty = defaults, dataset taken from the data
  std::string data_dir, out_dir;
  std::string device = "cpu";
  int64_t seed = 0;
  int64_t limit_train = 0, limit_val = 0;
  int workers = 2;
  bool progress = true;
  bool quiet = false;
  dist::DataParallelOptions dist;  // as TrainOptions::dist; the summed loss's gradients are summed over ranks
};

struct AeTrainSummary {
  int64_t epochs_run = 0;
  double first_val_loss = 0, final_val_loss = 0, best_val_loss = 0;
  int64_t best_epoch = -1;
  double seconds = 0;
  std::string best_path, last_path;
  int rank = 0, world_size = 1;
  std::string line() const;
};

// Trains the FGD network (DESIGN §6.6, §14; config `net`: the dataset's MotionAE / EmbeddingNet) on the
// dataset's training split; validates on the val
// split each epoch; writes <out>/fgd_net.safetensors (best validation loss) and <out>/fgd_net_last.safetensors
// (FGD-net files, infer/model_file.h) and <out>/metrics_ae.jsonl.
AeTrainSummary run_ae_training(const AeTrainOptions& opt);

}  // namespace ha2g::train
