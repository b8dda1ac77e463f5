// Data-parallel training: the launch environment, the distributed sampler, the c10d collectives and
// gradient buckets (two ranks as two threads of this process), sync-BN, and end to end through the ha2g
// executable on CPU/gloo — 2 ranks × B/2 equal 1 rank × B, a torchrun-style launch, a rank killed with
// SIGKILL mid-epoch and the run resumed bit for bit, and the one-line failures (timeout, mismatched config).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "data/build.h"
#include "data/loader.h"
#include "data/synth.h"
#include "io/safetensors.h"
#include "model/batch_norm.h"
#include "e2e.h"
#include "testing.h"
#include "train/distributed.h"
#include "train/launcher.h"

using namespace ha2g;
namespace fs = std::filesystem;
namespace dist = ha2g::train::dist;

namespace {

std::function<const char*(const char*)> env_of(std::map<std::string, std::string> m) {
  auto p = std::make_shared<std::map<std::string, std::string>>(std::move(m));
  return [p](const char* k) -> const char* {
    auto it = p->find(k);
    return it == p->end() ? nullptr : it->second.c_str();
  };
}

int free_port() {
  // Any port the kernel hands out for a moment; collisions with other tests are retried by the caller.
  static int next = 29000 + int(::getpid() % 2000) * 3;
  return next += 7;
}

// Runs `body(rank)` for two ranks on two threads with a group each over 127.0.0.1.
void two_ranks(const std::function<void(dist::Group&)>& body, int port = 0) {
  if (port == 0) port = free_port();
  auto one = [&](int rank) {
    dist::DistEnv e;
    e.rank = rank;
    e.world_size = 2;
    e.master_port = port;
    e.source = "test";
    auto g = dist::Group::create(e, "gloo", std::chrono::seconds(30));
    body(*g);
  };
  auto f1 = std::async(std::launch::async, one, 1);
  one(0);
  f1.get();
}

}  // namespace

// ---- environment ------------------------------------------------------------------------------------

TEST(DistEnv, TorchrunVariables) {
  auto e = dist::read_env(env_of({{"RANK", "3"}, {"WORLD_SIZE", "8"}, {"LOCAL_RANK", "1"}, {"LOCAL_WORLD_SIZE", "2"},
                                  {"MASTER_ADDR", "10.0.0.5"}, {"MASTER_PORT", "1234"}}));
  EXPECT_EQ(e.source, "torchrun");
  EXPECT_EQ(e.rank, 3);
  EXPECT_EQ(e.world_size, 8);
  EXPECT_EQ(e.local_rank, 1);
  EXPECT_EQ(e.local_world_size, 2);
  EXPECT_EQ(e.master_addr, "10.0.0.5");
  EXPECT_EQ(e.master_port, 1234);
  EXPECT_FALSE(e.launcher_store);
  EXPECT_TRUE(e.distributed());
}

TEST(DistEnv, SlurmVariablesUnderSrun) {
  auto e = dist::read_env(env_of({{"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "8"}, {"SLURM_LOCALID", "1"},
                                  {"SLURM_STEP_ID", "0"}, {"SLURM_NTASKS_PER_NODE", "4(x2)"},
                                  {"SLURM_LAUNCH_NODE_IPADDR", "10.1.2.3"}, {"SLURM_JOB_ID", "123456"}}));
  EXPECT_EQ(e.source, "slurm");
  EXPECT_EQ(e.rank, 5);
  EXPECT_EQ(e.world_size, 8);
  EXPECT_EQ(e.local_rank, 1);
  EXPECT_EQ(e.local_world_size, 4);
  EXPECT_EQ(e.master_addr, "10.1.2.3");
  EXPECT_EQ(e.master_port, 29500 + 123456 % 10000);
  // A batch script's own shell (no step): one process.
  EXPECT_FALSE(dist::read_env(env_of({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "8"}})).distributed());
  EXPECT_FALSE(dist::read_env(env_of({})).distributed());
}

TEST(DistEnv, BadValuesAreErrors) {
  EXPECT_THROW(dist::read_env(env_of({{"RANK", "2"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}})), Error);
  EXPECT_THROW(dist::read_env(env_of({{"RANK", "x"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}})), Error);
  EXPECT_THROW(dist::read_env(env_of({{"RANK", "0"}})), Error);
  EXPECT_THROW(dist::read_env(env_of({{"RANK", "0"}, {"WORLD_SIZE", "2"}})), Error);  // no MASTER_ADDR
  EXPECT_THROW(dist::read_env(env_of({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "70000"}})),
               Error);
  EXPECT_THROW(dist::choose_backend("mpi", torch::kCPU), Error);
  EXPECT_EQ(dist::choose_backend("auto", torch::kCPU), "gloo");
  if (!dist::have_nccl()) EXPECT_THROW(dist::choose_backend("nccl", torch::kCPU), Error);
}

TEST(Launcher, WorkerArgsDropLauncherOptions) {
  std::vector<std::string> a{"train", "--nproc-per-node", "2", "--config", "c.yml", "--master-port=5", "--out", "o"};
  EXPECT_EQ(train::worker_args(a), (std::vector<std::string>{"train", "--config", "c.yml", "--out", "o"}));
}

TEST(Sampling, RankRowsAndInterleaveAreInverse) {
  auto g = torch::arange(12).view({6, 2});
  auto r0 = dist::rank_rows(g, 0, 2), r1 = dist::rank_rows(g, 1, 2);
  EXPECT_TRUE(torch::equal(r0.select(1, 0), torch::tensor({0, 4, 8})));
  EXPECT_TRUE(torch::equal(dist::interleave_ranks(torch::stack({r0, r1})), g));
}

// ---- collectives (two ranks in two threads) ----------------------------------------------------------

TEST(Collectives, AllReduceGatherBroadcastAndAgreement) {
  two_ranks([](dist::Group& g) {
    auto t = torch::full({3}, double(g.rank() + 1), torch::kFloat64);
    g.allreduce_sum(t);
    EXPECT_TRUE(torch::equal(t, torch::full({3}, 3.0, torch::kFloat64)));
    auto all = g.all_gather(torch::tensor({int64_t(g.rank() * 10)}));
    EXPECT_EQ(all.size(0), 2);
    EXPECT_EQ(all[1][0].item<int64_t>(), 10);
    auto b = torch::full({2}, float(g.rank() + 5));
    g.broadcast(b, 1);
    EXPECT_EQ(b[0].item<float>(), 6.0f);
    dist::check_same_on_all_ranks(g, {{"config", 42}});
    try {
      dist::check_same_on_all_ranks(g, {{"config", 42}, {"dataset", uint64_t(g.rank())}});
      ADD_FAILURE() << "a different dataset was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("rank 1's dataset differs from rank 0's"), std::string::npos) << e.what();
    }
  });
}

TEST(Collectives, GradReducerAveragesInBucketsAndKeepsMissingGradientsUndefined) {
  two_ranks([](dist::Group& g) {
    torch::manual_seed(0);
    // Three parameters in buckets of at most 40 bytes: several buckets, launched during backward.
    auto a = torch::zeros({4}, torch::requires_grad()), b = torch::zeros({6}, torch::requires_grad()),
         unused = torch::zeros({2}, torch::requires_grad());
    dist::GradReducer red(g, {a, b, unused}, /*average=*/true, 40);
    EXPECT_GE(red.num_buckets(), 2);
    for (int it = 0; it < 2; ++it) {
      a.mutable_grad() = torch::Tensor();
      b.mutable_grad() = torch::Tensor();
      red.arm();
      const double k = g.rank() + 1 + it;  // rank 0: k, rank 1: k + 1
      auto loss = (a * k).sum() + (b * (2 * k)).sum();
      loss.backward();
      red.finish();
      const double mean = (2 * (1 + it) + 1) / 2.0;
      EXPECT_TRUE(torch::allclose(a.grad(), torch::full({4}, mean))) << a.grad();
      EXPECT_TRUE(torch::allclose(b.grad(), torch::full({6}, 2 * mean)));
      EXPECT_FALSE(unused.grad().defined());
    }
  });
}

TEST(Collectives, SyncBatchNormEqualsOneProcessOverTheWholeBatch) {
  torch::manual_seed(3);
  auto x = torch::randn({8, 3, 5, 4});
  // One process, the whole batch.
  auto ref = BatchNorm2d(3);
  auto xr = x.clone().requires_grad_(true);
  auto yr = ref(xr);
  (yr * yr.detach().sin()).sum().backward();
  std::vector<torch::Tensor> ys(2), gx(2), gw(2), rm(2), rv(2);
  two_ranks([&](dist::Group& g) {
    auto bn = BatchNorm2d(3);
    dist::Group* gp = &g;
    auto reduce = [gp](const torch::Tensor& t) { return dist::allreduce_sum_autograd(*gp, t); };
    auto xs = x.slice(0, g.rank() * 4, g.rank() * 4 + 4).clone().requires_grad_(true);
    auto y = synced_batch_norm(xs, bn->running_mean, bn->running_var, bn->num_batches_tracked, bn->weight, bn->bias,
                               bn->options.momentum(), bn->options.eps(), reduce);
    (y * y.detach().sin()).sum().backward();
    auto w = bn->weight.grad().clone();
    g.allreduce_sum(w);  // DDP sums (averages) the parameter gradients of the ranks
    ys[size_t(g.rank())] = y.detach();
    gx[size_t(g.rank())] = xs.grad();
    gw[size_t(g.rank())] = w;
    rm[size_t(g.rank())] = bn->running_mean.clone();
    rv[size_t(g.rank())] = bn->running_var.clone();
  });
  EXPECT_TRUE(torch::allclose(torch::cat(ys), yr.detach(), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(torch::cat(gx), xr.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(gw[0], ref->weight.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(rm[0], ref->running_mean, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(rv[1], ref->running_var, 1e-5, 1e-6));
  EXPECT_EQ(rm[0].sizes(), ref->running_mean.sizes());
}

TEST(Collectives, UnreachableStoreTimesOutWithAOneLineError) {
  dist::DistEnv e;
  e.rank = 1;
  e.world_size = 2;
  e.master_port = free_port();  // nobody listens
  e.source = "test";
  const auto t0 = std::chrono::steady_clock::now();
  try {
    dist::Group::create(e, "gloo", std::chrono::seconds(2));
    ADD_FAILURE() << "connected to nothing";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("cannot reach rank 0's store"), std::string::npos) << err.what();
    EXPECT_EQ(std::string(err.what()).find('\n'), std::string::npos) << err.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
}

// ---- end to end through the ha2g executable --------------------------------------------------------

namespace {

std::string exe() { return test::ha2g_exe(); }
using test::slurp;

// The "state" JSON in a training-state file's header (read without loading the tensors).
nlohmann::json state_meta(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  uint64_t n = 0;
  if (!f.read(reinterpret_cast<char*>(&n), 8) || n > (1u << 26)) return nullptr;
  std::string h(n, '\0');
  if (!f.read(h.data(), std::streamsize(n))) return nullptr;
  try {
    return nlohmann::json::parse(nlohmann::json::parse(h).at("__metadata__").at("state").get<std::string>());
  } catch (...) {
    return nullptr;
  }
}

class DistributedTraining : public ::testing::Test {
 protected:
  static inline std::string root, dataset, setup_error;
  static void SetUpTestSuite() {
    root = test::temp_dir("dist_e2e");
    try {
      dataset = test::synth_dataset(root, 1.0, 2, 11);
    } catch (const std::exception& e) {
      setup_error = e.what();
    }
  }
  static void TearDownTestSuite() { fs::remove_all(root); }
  void SetUp() override {
    if (!fs::exists(exe())) GTEST_SKIP() << "needs the ha2g executable (" << exe() << ")";
    ASSERT_TRUE(setup_error.empty()) << "synthetic corpus: " << setup_error;
  }

  // A tiny run whose 2 × B/2 and 1 × B iterations compute the same thing: no dropout, BN statistics over
  // all ranks, no terms that compare samples across the batch (contrastive) and no text path (its
  // embedding dropout is not a config value), D step not yet started. One iteration: see grad_diff.
  static std::string equivalent_args(const std::string& out, int64_t batch) {
    return " train --config " + test::source_dir() + "/configs/tiny.yml --data " + dataset + " --out " + out +
           " --epochs 1 --limit-train 4 --limit-val 4 --seed 3 --workers 1 --threads 1 --no-progress -q --sync-bn"
           " --set batch_size=" + std::to_string(batch) +
           " --set dropout_prob=0 --set input_context=audio --set loss_contrastive_pos_weight=0"
           " --set loss_contrastive_neg_weight=0 --set loss_warmup=100";
  }
  // The 1 × 4 reference run, made once per process (CTest runs each test in a process of its own).
  static std::string reference_run() {
    const std::string one = root + "/eq1";
    if (!fs::exists(one + "/last.safetensors")) {
      std::string out;
      EXPECT_EQ(test::run(exe() + equivalent_args(one, 4) + " --nproc-per-node 1", &out), 0) << out;
    }
    return one;
  }
  static std::map<std::string, torch::Tensor> state_tensors(const std::string& out, const std::string& prefix,
                                                            const std::string& suffix = "") {
    auto f = load_safetensors(out + "/last.safetensors");
    std::map<std::string, torch::Tensor> m;
    for (const auto& [k, v] : f.tensors)
      if (k.rfind(prefix, 0) == 0 && k.size() >= suffix.size() && k.compare(k.size() - suffix.size(), suffix.size(), suffix) == 0)
        m[k] = v.to(torch::kFloat64);
    return m;
  }
  static double max_param_diff(const std::string& a, const std::string& b) {
    auto ma = state_tensors(a, "model."), mb = state_tensors(b, "model.");
    EXPECT_EQ(ma.size(), mb.size());
    double d = 0;
    for (const auto& [k, t] : ma)
      if (mb.count(k) && k.find("num_batches_tracked") == std::string::npos)
        d = std::max(d, (t - mb[k]).abs().max().item<double>());
    return d;
  }
  // After one iteration every Adam's first moment is (1 − β1)·gradient, so comparing them compares the
  // averaged gradients of all 8 optimizers. (Not the parameters: Adam's first step moves each one by
  // ±lr whatever the gradient's size, so rounding-level gradients near 0 flip signs; and float rounding
  // grows by ~10× per stage through the ResNetSE34's 30-odd BatchNorms on the way back to its input, so
  // its early layers agree to ~1e-3, the generators and the audio heads to ~1e-6.) Relative L2 errors:
  // over everything, and the worst single tensor; also the BatchNorm running statistics after the step.
  struct GradDiff {
    double total = 0, worst = 0, running = 0;
    std::string worst_name;
  };
  static GradDiff grad_diff(const std::string& a, const std::string& b) {
    GradDiff g;
    auto ma = state_tensors(a, "opt.", ".exp_avg"), mb = state_tensors(b, "opt.", ".exp_avg");
    EXPECT_EQ(ma.size(), mb.size());
    EXPECT_GT(ma.size(), 100u);
    double num = 0, den = 0;
    for (const auto& [k, t] : ma) {
      if (!mb.count(k)) {
        ADD_FAILURE() << k << " missing";
        continue;
      }
      const double n = (t - mb[k]).norm().item<double>(), d = t.norm().item<double>();
      num += n * n;
      den += d * d;
      if (d > 0 && n / d > g.worst) {
        g.worst = n / d;
        g.worst_name = k;
      }
    }
    g.total = den > 0 ? std::sqrt(num / den) : INFINITY;
    auto ra = state_tensors(a, "model.", "running_var"), rb = state_tensors(b, "model.", "running_var");
    for (const auto& [k, t] : ra)
      if (rb.count(k)) g.running = std::max(g.running, ((t - rb[k]).abs() / t.abs()).max().item<double>());
    return g;
  }
};

}  // namespace

TEST_F(DistributedTraining, TwoRanksOfHalfBatchesEqualOneRankOfTheWholeBatch) {
  const std::string one = reference_run(), two = root + "/eq2", env = root + "/eq_env";
  std::string out;
  ASSERT_EQ(test::run(exe() + equivalent_args(two, 2) + " --nproc-per-node 2", &out), 0) << out;
  const GradDiff g = grad_diff(one, two);
  std::printf("1 x 4 vs 2 x 2 (sync BN), first-step gradients: relative error %.3g overall, worst tensor %.3g (%s); "
              "BN running variance %.3g\n", g.total, g.worst, g.worst_name.c_str(), g.running);
  EXPECT_LT(g.total, 5e-3);
  EXPECT_LT(g.worst, 3e-2) << g.worst_name;
  EXPECT_LT(g.running, 1e-4);
  // (That these can tell runs apart: PerRankBatchNormIsThePublishedBehaviourAndDiffers.)
  EXPECT_EQ(state_meta(one + "/last.safetensors").value("global_step", -1), 1);
  EXPECT_EQ(state_meta(two + "/last.safetensors").value("global_step", -1), 1);

  // A torchrun-style launch (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT set by the caller) is the same job.
  const std::string port = std::to_string(free_port() + 1000);
  const std::string envs = "MASTER_ADDR=127.0.0.1 MASTER_PORT=" + port + " WORLD_SIZE=2 ";
  const std::string cmd = "(RANK=1 LOCAL_RANK=1 " + envs + exe() + equivalent_args(env, 2) + " > " + root +
                          "/rank1.log 2>&1 &) ; RANK=0 LOCAL_RANK=0 " + envs + exe() + equivalent_args(env, 2);
  ASSERT_EQ(test::run(cmd, &out), 0) << out << slurp(root + "/rank1.log");
  EXPECT_EQ(max_param_diff(two, env), 0.0);
  // Only rank 0 writes.
  EXPECT_TRUE(fs::exists(env + "/metrics.jsonl"));
}

TEST_F(DistributedTraining, PerRankBatchNormIsThePublishedBehaviourAndDiffers) {
  const std::string one = reference_run(), bn = root + "/eq_bn";
  std::string args = equivalent_args(bn, 2);
  args.replace(args.find(" --sync-bn"), 10, "");
  std::string out;
  ASSERT_EQ(test::run(exe() + args + " --nproc-per-node 2", &out), 0) << out;
  const GradDiff g = grad_diff(one, bn);
  std::printf("1 x 4 vs 2 x 2 (per-rank BN), first-step gradients: relative error %.3g overall, worst tensor %.3g; "
              "BN running variance %.3g\n", g.total, g.worst, g.running);
  EXPECT_GT(g.total, 1e-1);
  EXPECT_GT(g.running, 1e-2);
}

TEST_F(DistributedTraining, KilledRankMidEpochThenResumeIsBitForBit) {
  const std::string straight = root + "/kr_straight", killed = root + "/kr_killed";
  auto args = [&](const std::string& out) {
    return exe() + " train --config " + test::source_dir() + "/configs/tiny.yml --data " + dataset + " --out " + out +
           " --epochs 2 --limit-train 8 --limit-val 4 --seed 5 --workers 1 --threads 1 --no-progress -q"
           " --set batch_size=2 --set loss_warmup=0 --save-every 1 --nproc-per-node 2";
  };
  std::string out;
  ASSERT_EQ(test::run(args(straight), &out), 0) << out;

  // The same run, in the background; SIGKILL to one worker once a state from the middle of epoch 1 exists.
  const std::string log = root + "/killed.log", rc = root + "/killed.rc";
  ASSERT_EQ(std::system(("(" + args(killed) + " > " + log + " 2>&1; echo $? > " + rc + ") & echo $! > " + root +
                         "/killed.pid").c_str()),
            0);
  bool fired = false;
  for (int i = 0; i < 3000 && !fs::exists(rc); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    auto st = state_meta(killed + "/last.safetensors");
    if (!fired && st.is_object() && st.value("next_epoch", 0) == 1 && st.value("next_batch", 0) >= 1) {
      // The launcher is the subshell's child; its workers are its children.
      std::string pids;
      test::run("pgrep -P $(pgrep -P $(cat " + root + "/killed.pid) -f 'ha2g train' | head -1)", &pids);
      std::istringstream is(pids);
      pid_t worker = 0;
      while (is >> worker) {
      }
      ASSERT_GT(worker, 0) << "no worker found: " << pids;
      ::kill(worker, SIGKILL);
      fired = true;
    }
  }
  ASSERT_TRUE(fired) << slurp(log);
  for (int i = 0; i < 600 && !fs::exists(rc); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(rc)) << "the job did not end after a rank was killed: " << slurp(log);
  EXPECT_NE(slurp(rc).substr(0, 1), "0");
  const std::string msg = slurp(log);
  EXPECT_NE(msg.find("was killed by SIGKILL"), std::string::npos) << msg;
  EXPECT_NE(msg.find("error: rank "), std::string::npos) << msg;

  // Resume: the state from mid-epoch 1 (sampler position, every RNG, all Adam moments) continues exactly.
  auto st = state_meta(killed + "/last.safetensors");
  ASSERT_TRUE(st.is_object());
  EXPECT_LT(st.value("global_step", 99), 4);
  ASSERT_EQ(test::run(args(killed) + " --resume", &out), 0) << out;
  auto fa = load_safetensors(straight + "/last.safetensors"), fb = load_safetensors(killed + "/last.safetensors");
  ASSERT_EQ(fa.tensors.size(), fb.tensors.size());
  for (const auto& [k, t] : fa.tensors) {
    ASSERT_TRUE(fb.has(k)) << k;
    EXPECT_TRUE(torch::equal(t, fb.at(k))) << k << " differs after the resume";
  }
  EXPECT_EQ(state_meta(killed + "/last.safetensors").value("global_step", -1), 4);
}

TEST_F(DistributedTraining, MismatchedConfigAndMissingPeerAreOneLineErrors) {
  const std::string base = exe() + " train --config " + test::source_dir() + "/configs/tiny.yml --data " + dataset +
                           " --epochs 1 --limit-train 4 --limit-val 4 --workers 0 --threads 1 --no-progress -q"
                           " --set batch_size=2";
  const std::string port = std::to_string(free_port() + 2000);
  const std::string envs = "MASTER_ADDR=127.0.0.1 MASTER_PORT=" + port + " WORLD_SIZE=2 ";
  std::string out;
  // Rank 1 started with another config value: refused at start-up by both ranks.
  const std::string cmd = "(RANK=1 " + envs + base + " --out " + root + "/mm1 --set hidden_size=32 --dist-timeout 20 > " +
                          root + "/mm_rank1.log 2>&1 &) ; RANK=0 " + envs + base + " --out " + root +
                          "/mm0 --dist-timeout 20";
  EXPECT_NE(test::run(cmd, &out), 0);
  EXPECT_NE(out.find("error: dist: rank 1's config differs from rank 0's"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(root + "/mm0/last.safetensors"));
  // WORLD_SIZE 2 and nobody else: a one-line error once --dist-timeout has passed, no hang.
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_NE(test::run("RANK=0 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(free_port() + 2000) +
                          " WORLD_SIZE=2 " + base + " --out " + root + "/alone --dist-timeout 3",
                      &out),
            0);
  EXPECT_EQ(out.rfind("error: dist: rank 0", 0), 0u) << out;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 60.0);
  // A baseline under a launcher: refused before any process group is formed (no peer, no wait).
  const auto t1 = std::chrono::steady_clock::now();
  const std::string cfg = test::source_dir() + "/configs/baselines/seq2seq_expressive.yml";
  EXPECT_NE(test::run("RANK=0 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(free_port() + 2000) +
                          " WORLD_SIZE=2 " + exe() + " train --config " + cfg + " --data " + dataset + " --out " +
                          root + "/baseline --dist-timeout 60 --no-progress -q",
                      &out),
            0);
  EXPECT_NE(out.find("error: " + cfg + ": model: seq2seq cannot be trained data-parallel yet (only hierarchy can)\n"),
            std::string::npos)
      << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_FALSE(fs::exists(root + "/baseline"));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 30.0);
}
