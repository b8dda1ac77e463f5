// Data-parallel training on PyTorch's c10d: the launch environment (torchrun, Slurm, ha2g --nproc-per-node)
// → a process group (Gloo on CPU, NCCL on CUDA), bucketed gradient all-reduce overlapped with backward,
// the config/dataset agreement check, and the small collectives the trainers need.
#pragma once
#include <torch/torch.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "model/forward.h"

namespace c10d {
class ProcessGroup;
class Store;
}  // namespace c10d

namespace ha2g::train::dist {

// What the launcher put in the environment.
struct DistEnv {
  int rank = 0, world_size = 1, local_rank = 0, local_world_size = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool launcher_store = false;  // the launcher hosts the TCPStore (ha2g --nproc-per-node): rank 0 is a client
  std::string source;           // "torchrun" (RANK/WORLD_SIZE...), "slurm" (SLURM_PROCID...), "" = none
  bool distributed() const { return !source.empty(); }
};

// Reads, in this order: RANK/WORLD_SIZE/LOCAL_RANK/LOCAL_WORLD_SIZE/MASTER_ADDR/MASTER_PORT (torchrun and
// ha2g --nproc-per-node), else SLURM_PROCID/SLURM_NTASKS/SLURM_LOCALID/SLURM_NTASKS_PER_NODE (srun; the
// address from MASTER_ADDR, else SLURM_LAUNCH_NODE_IPADDR; the port from MASTER_PORT, else 29500 +
// SLURM_JOB_ID % 10000). Neither: a single process (source ""). Error on malformed or inconsistent values.
// `getenv` is replaceable for tests.
DistEnv read_env(const std::function<const char*(const char*)>& getenv = nullptr);

// "gloo" for CPU, "nccl" for CUDA (`requested` overrides; "" or "auto" = by device). Error when this build
// lacks the backend (NCCL needs a CUDA LibTorch) or it does not fit the device.
std::string choose_backend(const std::string& requested, const torch::Device& device);
bool have_nccl();

// The process group of one training job. All ranks must call every collective in the same order.
class Group {
 public:
  // Connects to the store (rank 0 hosts it unless env.launcher_store) and creates the backend's process
  // group. `timeout` bounds start-up and every collective: a dead or stuck peer turns into an Error here,
  // not a hang. Error with a one-line reason (address unreachable, port in use, timeout).
  static std::unique_ptr<Group> create(const DistEnv& env, const std::string& backend, std::chrono::seconds timeout);
  // A second, independent group of the same ranks over the same store (its collectives never interleave
  // with this one's: the sync-BN reductions inside backward use one, the gradient buckets the other).
  std::unique_ptr<Group> sibling(const std::string& name);
  ~Group();

  int rank() const { return rank_; }
  int world_size() const { return world_; }
  const std::string& backend() const { return backend_; }
  bool is_main() const { return rank_ == 0; }

  // In-place sum over all ranks.
  void allreduce_sum(std::vector<torch::Tensor>& tensors);
  void allreduce_sum(torch::Tensor& t);
  // Launches an in-place sum and returns its handle (wait with wait()).
  struct Pending;
  std::shared_ptr<Pending> allreduce_sum_async(torch::Tensor t);
  void wait(const std::shared_ptr<Pending>& p);
  // (world_size, *t.shape): every rank's tensor (all ranks pass the same shape and dtype).
  torch::Tensor all_gather(const torch::Tensor& t);
  // In-place: rank `root`'s values everywhere.
  void broadcast(torch::Tensor& t, int root = 0);
  void barrier();
  // On the backend's device (CPU for gloo, the current CUDA device for nccl).
  torch::Device comm_device() const { return device_; }

 private:
  Group() = default;
  void connect(const std::string& prefix);
  DistEnv env_;
  int rank_ = 0, world_ = 1;
  std::string backend_;
  std::chrono::milliseconds timeout_{0};
  torch::Device device_ = torch::kCPU;
  c10::intrusive_ptr<c10d::Store> store_;
  c10::intrusive_ptr<c10d::ProcessGroup> pg_;
};

// Averages (or sums) the gradients of a fixed parameter list over all ranks, in buckets of about
// `bucket_bytes`. Between arm() and finish() a gradient hook copies each parameter's gradient into its
// bucket as backward produces it and launches that bucket's all-reduce as soon as the bucket is complete,
// so communication overlaps the rest of the backward pass. finish() waits, writes the reduced gradients
// back and leaves a parameter's gradient undefined when no rank produced one (so Adam skips it exactly as
// in one process).
class GradReducer {
 public:
  GradReducer(Group& group, std::vector<torch::Tensor> params, bool average, int64_t bucket_bytes = 25 << 20);
  ~GradReducer();
  GradReducer(const GradReducer&) = delete;
  GradReducer& operator=(const GradReducer&) = delete;
  void arm();     // before backward
  void finish();  // after backward, before the optimizer step
  int64_t num_buckets() const { return int64_t(buckets_.size()); }

 private:
  struct Bucket;
  void on_grad(size_t index, const torch::Tensor& grad);
  void launch(size_t bucket);
  Group& group_;
  bool average_;
  std::vector<torch::Tensor> params_;
  std::vector<std::unique_ptr<Bucket>> buckets_;
  std::vector<std::pair<size_t, int64_t>> where_;  // parameter → (bucket, offset)
  std::vector<uint8_t> seen_;
  bool armed_ = false;
  std::vector<unsigned> hook_ids_;
};

// Differentiable sum over ranks (the backward sums the incoming gradients too): the reducer behind
// --sync-bn (model/batch_norm.h).
torch::Tensor allreduce_sum_autograd(Group& group, const torch::Tensor& t);

// FNV-1a 64 of a string (config and dataset fingerprints).
uint64_t fingerprint(const std::string& s);

// Every rank passes its fingerprints (name → value); Error naming the first rank and item that differ
// from rank 0's (e.g. "rank 1: config differs from rank 0's (...)"). All ranks throw together.
void check_same_on_all_ranks(Group& group, const std::vector<std::pair<std::string, uint64_t>>& items);

// The rank's rows of a tensor drawn for the global batch: rows rank, rank + W, rank + 2W ... (the
// distributed sampler deals global-batch positions j·W + rank to rank `rank`, data/loader.h).
inline torch::Tensor rank_rows(const torch::Tensor& global, int rank, int world_size) {
  return shard_rows(global, world_size, rank);
}
// The inverse: all ranks' (b, ...) tensors → the global batch (W·b, ...) in position order.
torch::Tensor interleave_ranks(const torch::Tensor& gathered /* (W, b, ...) */);

// Writes `message` (one line) to the file named by TORCHELASTIC_ERROR_FILE when set, so a launcher
// (ha2g --nproc-per-node, torchrun) can report the failing rank's reason. Never throws.
void record_error(const std::string& message);

}  // namespace ha2g::train::dist

namespace ha2g::train::dist {

struct DataParallelOptions {
  std::string backend = "auto";  // auto (gloo on CPU, nccl on CUDA) | gloo | nccl
  int64_t timeout_s = 600;       // start-up and every collective
  bool sync_bn = false;          // batch statistics over all ranks (default: per rank, as published)
};

// One rank's view of a data-parallel job, for the trainers: the group, the sync-BN reducer, the random
// generator shared by all ranks (draws made for the global batch, each rank taking its rows), and the
// per-rank random states for checkpoints.
class DataParallel {
 public:
  // nullptr when the environment names no launch (a plain single-process run). `device`: "cuda" without
  // an index becomes cuda:LOCAL_RANK.
  static std::unique_ptr<DataParallel> from_env(const DataParallelOptions& o, torch::Device* device, uint64_t seed);
  ~DataParallel();

  Group& group() { return *group_; }
  int rank() const { return group_->rank(); }
  int world_size() const { return group_->world_size(); }
  bool is_main() const { return group_->is_main(); }
  const DistEnv& env() const { return env_; }
  at::Generator& shared_generator() { return shared_; }

  // Rank 0's parameters and buffers on every rank.
  void broadcast_module(torch::nn::Module& m);
  // Element-wise sums over ranks.
  std::vector<double> sum(const std::vector<double>& v);
  // Collective: every rank's generator states ("rng.cpu.rank<R>", "rng.cuda.rank<R>" when `device` is
  // CUDA) and the shared generator ("rng.shared"), for rank 0 to save.
  std::map<std::string, torch::Tensor> gather_rng_states(const torch::Device& device);
  // Restores this rank's generators from gathered states. False (and reseeded from (seed, rank, epoch))
  // when they came from a run with another world size.
  bool restore_rng_states(const std::map<std::string, torch::Tensor>& saved, const torch::Device& device, uint64_t seed,
                          int64_t epoch);

 private:
  DataParallel() = default;
  DistEnv env_;
  std::unique_ptr<Group> group_, bn_group_;
  at::Generator shared_;
  bool sync_bn_ = false;
};

}  // namespace ha2g::train::dist
