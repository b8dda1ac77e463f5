// Multi-threaded batch loader over a built dataset (data/store.h): seeded shuffling, batching and
// prefetching on worker threads. Used by the trainer and the evaluator.
#pragma once
#include <torch/torch.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "data/store.h"

namespace ha2g::data {

// One batch; B = batch size (the last batch may be smaller when drop_last is false).
struct Batch {
  torch::Tensor poses;       // (B, 34, D) float32 normalized dir vecs (D = 126 or 27)
  torch::Tensor keypoints;   // (B, 34, J, 3) float32 raw keypoints
  torch::Tensor mel;         // (B, 128, 70) float32 log-mel dB (float16 values)
  torch::Tensor audio;       // (B, 36267) float32
  torch::Tensor words;       // (B, 34) int64 word slots
  torch::Tensor speaker;     // (B,) int64 speaker (video) indices, ≥ 1 for known speakers
  torch::Tensor start_time;  // (B,) float64 seconds
  std::vector<int64_t> index;     // record indices within the split
  std::vector<std::string> vid;   // video ids
  int64_t size() const { return int64_t(index.size()); }
};

struct LoaderOptions {
  std::string split = "train";  // "train" | "val" | "test"
  int64_t batch_size = 96;
  bool shuffle = true;          // reshuffled every epoch from (seed, epoch)
  uint64_t seed = 0;
  bool drop_last = true;        // the published train and eval loops drop the last partial batch
  int workers = 2;              // worker threads decoding records (0 = decode on the calling thread)
  int prefetch = 4;             // batches decoded ahead of the consumer
  // Recompute the word slots with this vocabulary (e.g. a published checkpoint's) instead of the dataset's.
  std::shared_ptr<const Vocab> vocab;
  // Restrict to the first `limit` records of the split (0 = all); handy for quick runs and tests.
  int64_t limit = 0;
  // Distributed sampler: this process's share of every global batch of batch_size · world_size records
  // (positions rank, rank + world_size, ... of it), so the ranks together see the whole shuffled epoch in
  // the order one process with batch batch_size · world_size sees it. world_size > 1 needs drop_last.
  int rank = 0, world_size = 1;
};

// Usage:
//   Loader loader(Dataset::open(dir), opts);
//   for (int64_t epoch = 0; ...) { loader.start_epoch(epoch); while (auto b = loader.next()) use(*b); }
// The sequence of batches depends only on (seed, epoch, options), never on the thread count.
class Loader {
 public:
  Loader(std::shared_ptr<const Dataset> dataset, LoaderOptions options);
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  // Starts (or restarts) an epoch: computes its order and launches the workers. Called implicitly with
  // epoch 0 by the first next() when never called. `first_batch` > 0 resumes the epoch after that many
  // batches (the sampler position of a training state saved mid-epoch).
  void start_epoch(int64_t epoch, int64_t first_batch = 0);
  // The next batch of the current epoch, or nullopt at its end. Errors from workers (a corrupt record)
  // are rethrown here as ha2g::Error.
  std::optional<Batch> next();

  int64_t num_samples() const { return n_; }           // records used per epoch
  int64_t num_batches() const;                         // batches per epoch
  const Dataset& dataset() const { return *ds_; }
  const LoaderOptions& options() const { return opt_; }

  // Collates samples into a batch (also used for single-sample inference and by tests).
  static Batch collate(const std::vector<Sample>& samples, const std::vector<int64_t>& index);

 private:
  void stop_workers();
  void worker_loop();
  Batch make_batch(int64_t b) const;

  std::shared_ptr<const Dataset> ds_;
  LoaderOptions opt_;
  int split_ = 0;
  int64_t n_ = 0;
  std::vector<int64_t> order_;
  bool started_ = false;
  // Worker state: batches are produced in order; slot b is filled by whichever worker claimed it.
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::thread> threads_;
  std::map<int64_t, Batch> ready_;
  std::exception_ptr error_;
  int64_t error_batch_ = -1;
  int64_t next_claim_ = 0, next_out_ = 0, total_ = 0;
  bool stopping_ = false;
};

}  // namespace ha2g::data
