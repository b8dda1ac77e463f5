// Resumable training state as one safetensors file: model tensors, every Adam moment and step count, the
// CPU random generator, epoch and best-so-far, with the config as JSON metadata. Written atomically.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

namespace ha2g::train {

inline constexpr const char* kTrainStateFormat = "ha2g-train-state";
inline constexpr int kTrainStateVersion = 1;

// One optimizer with the names of the parameters it holds (the names identify the moments on disk).
struct NamedOptimizer {
  std::string name;                      // e.g. "g1", "audio", "dis", "ae"
  torch::optim::Adam* optimizer = nullptr;
  torch::nn::Module* module = nullptr;   // parameters are named by module->named_parameters()
  std::vector<torch::nn::Module*> extra_modules;  // further modules whose parameters it also holds
};

struct TrainState {
  int64_t next_epoch = 0;      // the epoch to run next (0-based)
  double best_metric = 1e10;   // best validation metric so far (FGD when available, else loss)
  int64_t best_epoch = -1;
  std::string best_metric_name = "val_loss";
  nlohmann::json extra = nlohmann::json::object();  // free-form (config, dataset, command line ...)
  // Position inside next_epoch for a state saved mid-epoch (0 = at its start): iterations done, and the
  // same counted in training windows (so a resume with another number of processes finds its place).
  int64_t next_batch = 0, next_window = 0;
  int64_t global_step = 0;                          // iterations done over the whole run
  std::map<std::string, torch::Tensor> tensors;     // further state, saved as "state.<name>" (per-rank RNGs ...)
};

// Writes model tensors ("model.<name>"), optimizer state ("opt.<opt>.<param>.exp_avg|exp_avg_sq" plus
// step counts and lr in metadata), the CPU generator state ("rng.cpu"; "rng.cuda" too for a model on CUDA) and
// `state`, with a content digest, atomically (a kill at any moment leaves the old file or the new one). The
// state it replaces is kept as previous_state_path(path) (a hard link), so a newest state that is later
// damaged still leaves one behind.
void save_train_state(const std::string& path, torch::nn::Module& model, const std::vector<NamedOptimizer>& opts,
                      const TrainState& state);

// "<dir>/last.safetensors" → "<dir>/last.prev.safetensors".
std::string previous_state_path(const std::string& path);

// Restores everything saved by save_train_state into `model` and `opts` (on the model's device). Error
// naming the file when the format is wrong or any tensor is missing, unexpected or mis-shaped.
TrainState load_train_state(const std::string& path, torch::nn::Module& model, const std::vector<NamedOptimizer>& opts,
                            bool restore_rng = true);

// Resume: the newest good state — `path`, else previous_state_path(path) when `path` is missing or fails
// validation (format, digest, names, shapes). `used` gets the file taken; `notes` one line per file passed
// over. Error when neither is usable (both reasons named).
TrainState resume_train_state(const std::string& path, torch::nn::Module& model, const std::vector<NamedOptimizer>& opts,
                              std::string* used, std::vector<std::string>* notes);

}  // namespace ha2g::train
