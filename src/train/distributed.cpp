// c10d process groups, gradient buckets and the start-up agreement check (see distributed.h).
#include "train/distributed.h"

#include <ATen/CPUGeneratorImpl.h>

#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef USE_C10D_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <mutex>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "model/batch_norm.h"

namespace ha2g::train::dist {
namespace {

// First line of a c10d/gloo message (they carry C++ frames and source positions after it).
std::string first_line(const std::string& s) {
  std::string l = s.substr(0, s.find('\n'));
  return l.size() > 300 ? l.substr(0, 300) + "..." : l;
}
std::string what_of(const std::exception& e) {
  if (auto* c = dynamic_cast<const c10::Error*>(&e)) return first_line(c->what_without_backtrace());
  return first_line(e.what());
}

int parse_int(const char* name, const char* v, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v, &end, 10);
  require(end != v && *end == '\0' && errno == 0 && x >= lo && x <= hi, std::string("environment ") + name,
          std::string("'") + v + "' is not an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  return int(x);
}

bool is_loopback(const std::string& a) { return a == "localhost" || a.rfind("127.", 0) == 0 || a == "::1"; }

}  // namespace

DistEnv read_env(const std::function<const char*(const char*)>& getenv_fn) {
  auto get = [&](const char* n) -> const char* {
    const char* v = getenv_fn ? getenv_fn(n) : std::getenv(n);
    return v && *v ? v : nullptr;
  };
  DistEnv e;
  constexpr int kMaxWorld = 1 << 16;
  if (get("RANK") || get("WORLD_SIZE")) {
    require(get("RANK") && get("WORLD_SIZE"), "environment", "RANK and WORLD_SIZE must be set together");
    e.source = "torchrun";
    e.world_size = parse_int("WORLD_SIZE", get("WORLD_SIZE"), 1, kMaxWorld);
    e.rank = parse_int("RANK", get("RANK"), 0, e.world_size - 1);
    e.local_rank = get("LOCAL_RANK") ? parse_int("LOCAL_RANK", get("LOCAL_RANK"), 0, e.world_size - 1) : e.rank;
    e.local_world_size =
        get("LOCAL_WORLD_SIZE") ? parse_int("LOCAL_WORLD_SIZE", get("LOCAL_WORLD_SIZE"), 1, e.world_size) : e.world_size;
    if (get("MASTER_ADDR")) e.master_addr = get("MASTER_ADDR");
    else require(e.world_size == 1, "environment", "MASTER_ADDR is not set (the address of rank 0's host)");
    if (get("MASTER_PORT")) e.master_port = parse_int("MASTER_PORT", get("MASTER_PORT"), 1, 65535);
    // The launcher hosts the store: ha2g --nproc-per-node, and torchrun's static rendezvous (its agent's store).
    e.launcher_store = (get("HA2G_LAUNCHER_STORE") && std::string(get("HA2G_LAUNCHER_STORE")) == "1") ||
                       (get("TORCHELASTIC_USE_AGENT_STORE") && std::string(get("TORCHELASTIC_USE_AGENT_STORE")) == "True");
  } else if (get("SLURM_PROCID") && (get("SLURM_STEP_ID") || get("SLURM_STEPID"))) {
    // Inside an srun step (a batch script's own shell also has SLURM_PROCID, but no step id).
    e.source = "slurm";
    const char* n = get("SLURM_STEP_NUM_TASKS") ? get("SLURM_STEP_NUM_TASKS") : get("SLURM_NTASKS");
    require(n != nullptr, "environment", "SLURM_PROCID is set but SLURM_NTASKS is not");
    e.world_size = parse_int("SLURM_NTASKS", n, 1, kMaxWorld);
    e.rank = parse_int("SLURM_PROCID", get("SLURM_PROCID"), 0, e.world_size - 1);
    e.local_rank = get("SLURM_LOCALID") ? parse_int("SLURM_LOCALID", get("SLURM_LOCALID"), 0, e.world_size - 1) : 0;
    if (const char* t = get("SLURM_NTASKS_PER_NODE")) {
      // "4" or "4(x2)": the first number is this node's count in the common homogeneous case.
      e.local_world_size = std::max(1, std::atoi(t));
    }
    if (get("MASTER_ADDR")) e.master_addr = get("MASTER_ADDR");
    else if (get("SLURM_LAUNCH_NODE_IPADDR")) e.master_addr = get("SLURM_LAUNCH_NODE_IPADDR");
    else require(e.world_size == 1, "environment", "under srun set MASTER_ADDR (or SLURM_LAUNCH_NODE_IPADDR) to rank 0's host");
    if (get("MASTER_PORT")) e.master_port = parse_int("MASTER_PORT", get("MASTER_PORT"), 1, 65535);
    else if (get("SLURM_JOB_ID")) e.master_port = 29500 + int(std::strtoul(get("SLURM_JOB_ID"), nullptr, 10) % 10000);
  }
  return e;
}

bool have_nccl() {
#ifdef USE_C10D_NCCL
  return true;
#else
  return false;
#endif
}

std::string choose_backend(const std::string& requested, const torch::Device& device) {
  // auto: NCCL on CUDA when compiled in, else Gloo (which also reduces CUDA tensors, more slowly).
  std::string b = requested.empty() || requested == "auto" ? (device.is_cuda() && have_nccl() ? "nccl" : "gloo") : requested;
  require(b == "gloo" || b == "nccl", "--dist-backend", "'" + b + "' is not a backend (gloo | nccl | auto)");
  if (b == "nccl") {
    require(have_nccl(), "--dist-backend", "nccl needs a CUDA build of LibTorch (this ha2g was built without it); use gloo");
    require(device.is_cuda(), "--dist-backend", "nccl needs --device cuda");
  }
  return b;
}

// ---- Group ----------------------------------------------------------------------------------------

struct Group::Pending {
  c10::intrusive_ptr<c10d::Work> work;
  std::string what;
};

std::unique_ptr<Group> Group::create(const DistEnv& env, const std::string& backend, std::chrono::seconds timeout) {
  require(timeout.count() > 0, "--dist-timeout", "must be positive");
  std::unique_ptr<Group> g(new Group());
  g->rank_ = env.rank;
  g->world_ = env.world_size;
  g->backend_ = backend;
  g->timeout_ = std::chrono::duration_cast<std::chrono::milliseconds>(timeout);
  const std::string where = "dist: rank " + std::to_string(env.rank);
  const std::string addr = env.master_addr + ":" + std::to_string(env.master_port);
  c10d::TCPStoreOptions so;
  so.port = uint16_t(env.master_port);
  so.isServer = env.rank == 0 && !env.launcher_store;
  so.numWorkers = env.world_size;
  so.waitWorkers = false;
  so.timeout = g->timeout_;
  try {
    g->store_ = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
  } catch (const std::exception& e) {
    if (so.isServer)
      fail(where, "cannot host the rendezvous store on " + addr + " (port in use? set MASTER_PORT): " + what_of(e));
    fail(where, "cannot reach rank 0's store at " + addr + " within " + std::to_string(timeout.count()) +
                    " s (wrong MASTER_ADDR/MASTER_PORT, or rank 0 not started): " + what_of(e));
  }
  g->env_ = env;
  g->connect("ha2g");
  g->barrier();
  return g;
}


void Group::connect(const std::string& prefix) {
  const std::string where = "dist: rank " + std::to_string(rank_);
  const std::string addr = env_.master_addr + ":" + std::to_string(env_.master_port);
  auto store = c10::make_intrusive<c10d::PrefixStore>(prefix, store_);
  try {
    if (backend_ == "gloo") {
      auto o = c10d::ProcessGroupGloo::Options::create(timeout_);
      if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"))
        o->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
      else if (is_loopback(env_.master_addr))
        o->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
      else
        o->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
      o->threads = 2;
      pg_ = c10::make_intrusive<c10d::ProcessGroupGloo>(store, env_.rank, env_.world_size, o);
    } else {
#ifdef USE_C10D_NCCL
      auto o = c10d::ProcessGroupNCCL::Options::create();
      o->timeout = timeout_;
      pg_ = c10::make_intrusive<c10d::ProcessGroupNCCL>(store, env_.rank, env_.world_size, o);
      device_ = torch::Device(torch::kCUDA, c10::DeviceIndex(env_.local_rank));
#else
      fail("--dist-backend", "nccl is not in this build");
#endif
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    fail(where, "cannot set up the " + backend_ + " process group with " + std::to_string(env_.world_size) +
                    " ranks via " + addr + " within " + std::to_string(timeout_.count() / 1000) + " s: " + what_of(e));
  }
}

std::unique_ptr<Group> Group::sibling(const std::string& name) {
  std::unique_ptr<Group> g(new Group());
  g->env_ = env_;
  g->rank_ = rank_;
  g->world_ = world_;
  g->backend_ = backend_;
  g->timeout_ = timeout_;
  g->device_ = device_;
  g->store_ = store_;
  g->connect("ha2g/" + name);
  g->barrier();
  return g;
}

Group::~Group() = default;

void Group::wait(const std::shared_ptr<Pending>& p) {
  try {
    p->work->wait(timeout_);
  } catch (const std::exception& e) {
    fail("dist: rank " + std::to_string(rank_), p->what + " failed (a rank died or timed out after " +
                                                   std::to_string(timeout_.count() / 1000) + " s): " + what_of(e));
  }
}

std::shared_ptr<Group::Pending> Group::allreduce_sum_async(torch::Tensor t) {
  auto p = std::make_shared<Pending>();
  p->what = "all-reduce";
  std::vector<torch::Tensor> v{std::move(t)};
  try {
    p->work = pg_->allreduce(v);
  } catch (const std::exception& e) {
    fail("dist: rank " + std::to_string(rank_), "all-reduce failed: " + what_of(e));
  }
  return p;
}

void Group::allreduce_sum(std::vector<torch::Tensor>& ts) {
  if (ts.empty()) return;
  // One flat buffer: one collective, and tensors of any device/layout.
  std::vector<torch::Tensor> flat;
  for (auto& t : ts) flat.push_back(t.detach().to(device_, torch::kFloat64).reshape({-1}));
  auto buf = torch::cat(flat);
  wait(allreduce_sum_async(buf));
  int64_t off = 0;
  for (auto& t : ts) {
    const int64_t n = t.numel();
    t.copy_(buf.narrow(0, off, n).view(t.sizes()).to(t.device(), t.scalar_type()));
    off += n;
  }
}

void Group::allreduce_sum(torch::Tensor& t) {
  std::vector<torch::Tensor> v{t};
  allreduce_sum(v);
}

torch::Tensor Group::all_gather(const torch::Tensor& t) {
  auto in = t.detach().to(device_).contiguous();
  std::vector<std::vector<torch::Tensor>> out(1);
  for (int r = 0; r < world_; ++r) out[0].push_back(torch::empty_like(in));
  std::vector<torch::Tensor> inv{in};
  auto p = std::make_shared<Pending>();
  p->what = "all-gather";
  try {
    p->work = pg_->allgather(out, inv);
  } catch (const std::exception& e) {
    fail("dist: rank " + std::to_string(rank_), "all-gather failed: " + what_of(e));
  }
  wait(p);
  return torch::stack(out[0]).to(t.device());
}

void Group::broadcast(torch::Tensor& t, int root) {
  auto buf = t.detach().to(device_).contiguous();
  std::vector<torch::Tensor> v{buf};
  c10d::BroadcastOptions o;
  o.rootRank = root;
  auto p = std::make_shared<Pending>();
  p->what = "broadcast";
  try {
    p->work = pg_->broadcast(v, o);
  } catch (const std::exception& e) {
    fail("dist: rank " + std::to_string(rank_), "broadcast failed: " + what_of(e));
  }
  wait(p);
  torch::NoGradGuard ng;
  if (!buf.is_same(t)) t.copy_(buf);
}

void Group::barrier() {
  // A tiny all-reduce rather than ProcessGroup::barrier: it honours the timeout the same way on every backend.
  auto t = torch::ones({1}, torch::TensorOptions().device(device_));
  wait(allreduce_sum_async(t));
}

// ---- GradReducer ----------------------------------------------------------------------------------

struct GradReducer::Bucket {
  torch::Tensor flat;
  std::vector<size_t> members;
  size_t pending = 0;
  bool ready = false, launched = false;
  std::shared_ptr<Group::Pending> work;
};

GradReducer::GradReducer(Group& group, std::vector<torch::Tensor> params, bool average, int64_t bucket_bytes)
    : group_(group), average_(average), params_(std::move(params)) {
  // Backward produces gradients roughly in reverse order of construction: fill buckets from the end.
  // Sizes first, then one allocation per bucket (growing a bucket per parameter is quadratic: seconds at
  // start-up for the full model).
  where_.resize(params_.size());
  std::vector<int64_t> sizes;
  std::vector<torch::TensorOptions> options;
  for (size_t k = params_.size(); k-- > 0;) {
    const auto& p = params_[k];
    require(p.defined() && p.requires_grad(), "dist", "gradient reducer: parameter without gradient");
    const int64_t bytes = p.numel() * int64_t(p.element_size());
    const bool fits = !buckets_.empty() && sizes.back() * int64_t(p.element_size()) + bytes <= bucket_bytes &&
                      options.back().dtype() == p.dtype() && options.back().device() == p.device();
    if (!fits) {
      buckets_.push_back(std::make_unique<Bucket>());
      sizes.push_back(0);
      options.push_back(p.options().requires_grad(false));
    }
    where_[k] = {buckets_.size() - 1, sizes.back()};
    buckets_.back()->members.push_back(k);
    sizes.back() += p.numel();
  }
  for (size_t i = 0; i < buckets_.size(); ++i) buckets_[i]->flat = torch::zeros({sizes[i]}, options[i]);
  seen_.assign(params_.size(), 0);
  for (size_t k = 0; k < params_.size(); ++k)
    hook_ids_.push_back(params_[k].register_hook([this, k](torch::Tensor g) { on_grad(k, g); }));
}

GradReducer::~GradReducer() {
  for (size_t k = 0; k < params_.size(); ++k) params_[k].remove_hook(hook_ids_[k]);
}

void GradReducer::arm() {
  for (auto& b : buckets_) {
    b->flat.zero_();
    b->pending = b->members.size();
    b->ready = b->launched = false;
    b->work.reset();
  }
  std::fill(seen_.begin(), seen_.end(), 0);
  armed_ = true;
}

void GradReducer::on_grad(size_t k, const torch::Tensor& grad) {
  if (!armed_ || !grad.defined()) return;
  auto [bi, off] = where_[k];
  auto& b = *buckets_[bi];
  auto slot = b.flat.narrow(0, off, params_[k].numel()).view(params_[k].sizes());
  {
    torch::NoGradGuard ng;
    slot.add_(grad.detach());
  }
  if (seen_[k]) return;
  seen_[k] = 1;
  if (--b.pending == 0) {
    b.ready = true;
    // Launch in bucket order only, so every rank issues the same collectives in the same order even when
    // gradients arrive in a different order.
    for (size_t i = 0; i < buckets_.size() && buckets_[i]->ready; ++i)
      if (!buckets_[i]->launched) launch(i);
  }
}

void GradReducer::launch(size_t i) {
  auto& b = *buckets_[i];
  b.launched = true;
  b.work = group_.allreduce_sum_async(b.flat);
}

void GradReducer::finish() {
  require(armed_, "dist", "gradient reducer finished without arm()");
  armed_ = false;
  for (size_t i = 0; i < buckets_.size(); ++i)
    if (!buckets_[i]->launched) launch(i);
  // Which parameters got a gradient on any rank (one tiny collective): the rest keep none, as in one process.
  auto present = torch::zeros({int64_t(params_.size())}, torch::kFloat32);
  for (size_t k = 0; k < params_.size(); ++k) present[int64_t(k)] = float(seen_[k]);
  group_.allreduce_sum(present);
  for (auto& b : buckets_) group_.wait(b->work);
  const double scale = average_ ? 1.0 / double(group_.world_size()) : 1.0;
  torch::NoGradGuard ng;
  auto pres = present.accessor<float, 1>();
  for (size_t k = 0; k < params_.size(); ++k) {
    auto& p = params_[k];
    if (pres[int64_t(k)] == 0.0f) {
      p.mutable_grad() = torch::Tensor();
      continue;
    }
    auto [bi, off] = where_[k];
    auto g = buckets_[bi]->flat.narrow(0, off, p.numel()).view(p.sizes());
    if (scale != 1.0) g = g * scale;
    if (p.grad().defined())
      p.mutable_grad().copy_(g);
    else
      p.mutable_grad() = g.clone();
  }
}

// ---- differentiable all-reduce (sync BN) -----------------------------------------------------------

namespace {
struct AllReduceSum : public torch::autograd::Function<AllReduceSum> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, int64_t group) {
    ctx->saved_data["group"] = group;
    auto y = x.detach().clone().contiguous();
    reinterpret_cast<Group*>(group)->allreduce_sum(y);
    return y;
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list g) {
    auto* group = reinterpret_cast<Group*>(ctx->saved_data["group"].toInt());
    auto y = g[0].detach().clone().contiguous();
    group->allreduce_sum(y);
    return {y, torch::Tensor()};
  }
};
}  // namespace

torch::Tensor allreduce_sum_autograd(Group& group, const torch::Tensor& t) {
  return AllReduceSum::apply(t, int64_t(reinterpret_cast<intptr_t>(&group)));
}

// ---- agreement, sampling helpers ---------------------------------------------------------------------

uint64_t fingerprint(const std::string& s) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

void check_same_on_all_ranks(Group& group, const std::vector<std::pair<std::string, uint64_t>>& items) {
  auto mine = torch::empty({int64_t(items.size())}, torch::kInt64);
  for (size_t i = 0; i < items.size(); ++i) mine[int64_t(i)] = int64_t(items[i].second);
  auto all = group.all_gather(mine);  // (W, n)
  auto a = all.accessor<int64_t, 2>();
  for (int r = 1; r < group.world_size(); ++r)
    for (size_t i = 0; i < items.size(); ++i)
      if (a[r][int64_t(i)] != a[0][int64_t(i)]) {
        char h0[32], hr[32];
        std::snprintf(h0, sizeof h0, "%016llx", (unsigned long long)a[0][int64_t(i)]);
        std::snprintf(hr, sizeof hr, "%016llx", (unsigned long long)a[r][int64_t(i)]);
        fail("dist", "rank " + std::to_string(r) + "'s " + items[i].first + " differs from rank 0's (" + hr + " vs " +
                         h0 + "): every rank must be started with the same config, options and dataset");
      }
}

torch::Tensor interleave_ranks(const torch::Tensor& gathered) {
  // (W, b, ...) → (b, W, ...) → (b·W, ...): position j·W + r holds rank r's j-th row.
  auto t = gathered.transpose(0, 1).contiguous();
  std::vector<int64_t> shape{t.size(0) * t.size(1)};
  for (int64_t d = 2; d < t.dim(); ++d) shape.push_back(t.size(d));
  return t.reshape(shape);
}

void record_error(const std::string& message) {
  const char* path = std::getenv("TORCHELASTIC_ERROR_FILE");
  if (!path || !*path) return;
  try {
    // The format torchrun reads back: {"message": {"message": ..., "extraInfo": {"timestamp": ...}}}.
    nlohmann::json j = {{"message", {{"message", message}, {"extraInfo", {{"timestamp", std::to_string(std::time(nullptr))}}}}}};
    std::ofstream f(path, std::ios::trunc);
    f << j.dump() << "\n";
  } catch (...) {
  }
}

}  // namespace ha2g::train::dist

// ---- DataParallel ---------------------------------------------------------------------------------

namespace ha2g::train::dist {

std::unique_ptr<DataParallel> DataParallel::from_env(const DataParallelOptions& o, torch::Device* device, uint64_t seed) {
  DistEnv env = read_env();
  if (!env.distributed()) {
    require(!o.sync_bn, "--sync-bn", "needs a distributed launch (--nproc-per-node, torchrun or srun)");
    return nullptr;
  }
  if (device->is_cuda() && !device->has_index()) *device = torch::Device(torch::kCUDA, c10::DeviceIndex(env.local_rank));
  const std::string backend = choose_backend(o.backend, *device);
  std::unique_ptr<DataParallel> dp(new DataParallel());
  dp->env_ = env;
  dp->group_ = Group::create(env, backend, std::chrono::seconds(o.timeout_s));
  dp->shared_ = at::make_generator<at::CPUGeneratorImpl>(seed * 2654435761ULL + 0x5eedULL);
  if (o.sync_bn) {
    dp->bn_group_ = dp->group_->sibling("bn");
    Group* g = dp->bn_group_.get();
    set_batch_stats_reducer([g](const torch::Tensor& t) { return allreduce_sum_autograd(*g, t); });
    dp->sync_bn_ = true;
  }
  return dp;
}

DataParallel::~DataParallel() {
  if (sync_bn_) set_batch_stats_reducer(nullptr);
}

void DataParallel::broadcast_module(torch::nn::Module& m) {
  torch::NoGradGuard ng;
  for (auto& p : m.parameters()) {
    auto t = p.detach();
    group_->broadcast(t, 0);
  }
  for (auto& b : m.buffers()) group_->broadcast(b, 0);
}

std::vector<double> DataParallel::sum(const std::vector<double>& v) {
  if (v.empty()) return v;
  auto t = torch::tensor(v, torch::kFloat64);
  group_->allreduce_sum(t);
  return std::vector<double>(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
}

namespace {
torch::Tensor cpu_state() {
  auto gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  return gen.get_state().clone();
}
void set_cpu_state(const torch::Tensor& s) {
  auto gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(s);
}
}  // namespace

std::map<std::string, torch::Tensor> DataParallel::gather_rng_states(const torch::Device& device) {
  std::map<std::string, torch::Tensor> out;
  auto all = group_->all_gather(cpu_state());
  for (int r = 0; r < world_size(); ++r) out["rng.cpu.rank" + std::to_string(r)] = all[r].clone();
  if (device.is_cuda()) {
    auto cuda = at::globalContext().defaultGenerator(device).get_state();
    auto allc = group_->all_gather(cuda);
    for (int r = 0; r < world_size(); ++r) out["rng.cuda.rank" + std::to_string(r)] = allc[r].clone();
  }
  {
    std::lock_guard<std::mutex> lock(shared_.mutex());
    out["rng.shared"] = shared_.get_state().clone();
  }
  out["world_size"] = torch::tensor(int64_t(world_size()));
  return out;
}

bool DataParallel::restore_rng_states(const std::map<std::string, torch::Tensor>& saved, const torch::Device& device,
                                      uint64_t seed, int64_t epoch) {
  auto it = saved.find("rng.shared");
  if (it != saved.end()) {
    std::lock_guard<std::mutex> lock(shared_.mutex());
    shared_.set_state(it->second);
  }
  auto ws = saved.find("world_size");
  const std::string me = std::to_string(rank());
  const bool same = ws != saved.end() && ws->second.item<int64_t>() == world_size() && saved.count("rng.cpu.rank" + me);
  if (same) {
    set_cpu_state(saved.at("rng.cpu.rank" + me));
    auto c = saved.find("rng.cuda.rank" + me);
    if (device.is_cuda() && c != saved.end()) {
      at::Generator g = at::globalContext().defaultGenerator(device);  // a handle to the device's generator
      g.set_state(c->second);
    }
    return true;
  }
  // Another world size: the per-rank streams (dropout) cannot continue; start fresh ones per rank.
  const uint64_t s = seed * 1000003ULL + uint64_t(epoch) * 7919ULL + uint64_t(rank()) + 1ULL;
  torch::manual_seed(s);
  return false;
}

}  // namespace ha2g::train::dist
