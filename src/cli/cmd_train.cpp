// `ha2g train` (HA2G or a baseline on a built dataset, resumable) and `ha2g train-ae` (the FGD motion autoencoder).
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "cli/command.h"
#include "common/error.h"
#include "common/runtime.h"
#include "model/config.h"
#include "train/distributed.h"
#include "train/launcher.h"
#include "train/trainer.h"

namespace ha2g::cli {
namespace {

// Data-parallel options shared by train and train-ae.
struct DistArgs {
  int nproc = 0, master_port = 0;
  std::string backend = "auto";
  int64_t timeout = 600;
  bool sync_bn = false;
};

void add_dist_options(CLI::App& app, DistArgs& d) {
  app.add_option("--nproc-per-node", d.nproc,
                 "start N worker processes on this machine (data-parallel; torchrun/srun set the environment instead)");
  app.add_option("--master-port", d.master_port, "with --nproc-per-node: the rendezvous port (default: a free one)");
  app.add_option("--dist-backend", d.backend, "auto (gloo on CPU, nccl on CUDA) | gloo | nccl")->capture_default_str();
  app.add_option("--dist-timeout", d.timeout, "seconds before a missing or stuck rank fails the job")->capture_default_str();
  app.add_flag("--sync-bn", d.sync_bn, "BatchNorm statistics over all ranks (default: per rank, as published)");
}

// This process's arguments after the program name, as given (/proc/self/cmdline).
std::vector<std::string> own_args() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  std::vector<std::string> v;
  std::string s = ss.str(), cur;
  for (char c : s) {
    if (c == '\0') {
      v.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!v.empty()) v.erase(v.begin());
  return v;
}

// --nproc-per-node: become the launcher. Returns true (and the job's exit code) when it did.
bool maybe_launch(const DistArgs& d, int* code) {
  if (d.nproc <= 0) return false;
  require(!train::dist::read_env().distributed(), "--nproc-per-node",
          "this process was already started by a launcher (RANK/WORLD_SIZE or srun are set)");
  train::LaunchOptions lo;
  lo.nproc = d.nproc;
  lo.master_port = d.master_port;
  lo.timeout_s = d.timeout;
  lo.args = train::worker_args(own_args());
  *code = train::launch_local(lo);
  return true;
}

// Workers sharing this machine share its cores (as torchrun's OMP_NUM_THREADS=1 default, but by count).
void use_cores(int threads) {
  if (threads == 0) {
    auto env = train::dist::read_env();
    if (env.distributed() && env.local_world_size > 1)
      threads = std::max(1, int(std::thread::hardware_concurrency()) / env.local_world_size);
  }
  use_all_cores(threads);
  reuse_freed_memory();
}

Command train_cmd(
    "train",
    {"--config FILE --data DIR --out DIR [--ae AE] [--resume] [--device cpu|cuda] [--nproc-per-node N] [--sync-bn]",
     "the published training schedule, HA2G or a baseline (resumable; FGD validation with --ae)",
     "ha2g train --config configs/tiny.yml --data synth --out run1"},
    "Train HA2G, or one of the paper's baselines (configs/baselines/*.yml: model seq2seq | speech2gesture |\n"
    "joint_embedding | multimodal_context, docs/baselines.md), on a dataset built with `ha2g dataset build`.\n"
    "Writes <out>/best.safetensors (best validation metric: FGD with --ae, else the validation L1),\n"
    "<out>/checkpoint_NNN.safetensors every `checkpoint_every` epochs, <out>/last.safetensors (resume state:\n"
    "model, optimizers, epoch, RNG), <out>/metrics.jsonl (one JSON object per epoch) and <out>/config.yml.\n"
    "HA2G trains data-parallel on several processes (docs/training.md; not the baselines yet): --nproc-per-node N\n"
    "on one machine, or under torchrun / srun (one process per device; the environment names the ranks).\n"
    "batch_size is per process.\n"
    "Example: ha2g train --config configs/tiny.yml --data ds --out run --nproc-per-node 2",
    [](CLI::App& app) {
      struct Args {
        std::string config, data, out, device = "cpu", ae;
        bool resume = false, quiet = false, no_progress = false;
        int64_t seed = -1, epochs = -1, limit_train = 0, limit_val = 0;
        int threads = 0, workers = -1;
        int64_t save_every = 0;
        DistArgs dist;
        std::vector<std::string> sets;
      };
      auto a = std::make_shared<Args>();
      app.add_option("--config", a->config, "YAML config (configs/ted_expressive.yml ...)")->required();
      app.add_option("--data", a->data, "dataset folder")->required();
      app.add_option("--out", a->out, "output folder for checkpoints and metrics")->required();
      app.add_option("--device", a->device, "cpu | cuda | cuda:N")->capture_default_str();
      app.add_flag("--resume", a->resume, "continue the run in --out from its last.safetensors");
      app.add_option("--seed", a->seed, "random seed (default: config random_seed, else 0)");
      app.add_option("--epochs", a->epochs, "number of epochs (overrides the config)");
      app.add_option("--ae", a->ae, "FGD feature network (ha2g train-ae output): FGD in validation, best = lowest FGD");
      app.add_option("--set", a->sets, "config override key=value (repeatable), e.g. --set batch_size=32");
      app.add_option("--limit-train", a->limit_train, "use only the first N training windows");
      app.add_option("--limit-val", a->limit_val, "use only the first N validation windows");
      app.add_option("--threads", a->threads, "CPU threads (0 = all cores)");
      app.add_option("--workers", a->workers, "data loader threads (default: config loader_workers)");
      app.add_option("--save-every", a->save_every,
                     "also save the resume state every N iterations (0 = after each epoch only)");
      app.add_flag("--no-progress", a->no_progress, "no progress bar");
      app.add_flag("-q,--quiet", a->quiet, "only the final summary line");
      add_dist_options(app, a->dist);
      return [a]() {
        if (int code = 0; maybe_launch(a->dist, &code)) return code;
        use_cores(a->threads);
        train::TrainOptions o;
        o.config = load_model_config(a->config);
        for (const auto& s : a->sets) apply_config_override(o.config, s);
        o.config_source = a->config;
        o.data_dir = a->data;
        o.out_dir = a->out;
        o.device = a->device;
        o.resume = a->resume;
        o.seed = a->seed;
        o.epochs = a->epochs;
        o.ae_path = a->ae;
        o.limit_train = a->limit_train;
        o.limit_val = a->limit_val;
        o.workers = a->workers;
        o.progress = !a->no_progress && !a->quiet;
        o.quiet = a->quiet;
        o.save_every = a->save_every;
        o.dist = {a->dist.backend, a->dist.timeout, a->dist.sync_bn};
        auto s = train::run_training(o);
        if (s.rank == 0) std::printf("%s\n", s.line().c_str());
        return 0;
      };
    });

Command train_ae_cmd(
    "train-ae",
    {"--data DIR --out DIR [--dataset ted_expressive|ted_gesture] [--epochs N] [--device cpu|cuda]",
     "trains the FGD feature network (MotionAE; TED Gesture: EmbeddingNet)",
     "ha2g train-ae --data synth --out fgd --epochs 20"},
    "Train the FGD feature network of the dataset's skeleton (DESIGN §6.6; --set net=motion_ae|embedding_net\n"
    "picks either). TED-Expressive: the MotionAE, L1 + frame-difference L1 + cos_weight·Σ(1−cos), Adam, step LR\n"
    "(configs/fgd_ae_ted_expressive.yml). TED Gesture: the EmbeddingNet in pose mode with the loss of\n"
    "train_feature_extractor.py, which trained the published checkpoint (per-window L1 + frame-difference L1;\n"
    "--train-iter-embed drops the difference term, as train.py's train_iter_embed; configs/fgd_ae_ted_gesture.yml\n"
    "has the published schedule). Settings: --config (without it the defaults, for the dataset's skeleton) and\n"
    "--set KEY=VALUE; `--config-help` lists the keys. Writes <out>/fgd_net.safetensors (best validation loss), <out>/fgd_net_last.safetensors and\n"
    "<out>/metrics_ae.jsonl. Data-parallel as ha2g train (--nproc-per-node, torchrun, srun): batch_size is per\n"
    "process; the ranks' gradients of the summed loss are summed.",
    [](CLI::App& app) {
      auto o = std::make_shared<train::AeTrainOptions>();
      auto config = std::make_shared<std::string>();
      auto sets = std::make_shared<std::vector<std::string>>();
      auto epochs = std::make_shared<int64_t>(-1);
      auto fixed_slope = std::make_shared<bool>(false);
      auto threads = std::make_shared<int>(0);
      auto no_progress = std::make_shared<bool>(false);
      auto config_help = std::make_shared<bool>(false);
      auto dist = std::make_shared<DistArgs>();
      auto dataset = std::make_shared<std::string>();
      auto iter_embed = std::make_shared<bool>(false);
      app.add_option("--data", o->data_dir, "dataset folder");
      app.add_option("--dataset", *dataset, "skeleton the data must have (same as --set dataset=NAME)")
          ->check(CLI::IsMember({"ted_expressive", "ted_gesture"}));
      app.add_option("--out", o->out_dir, "output folder");
      app.add_option("--config", *config, "YAML settings (AeConfig keys; see --config-help)");
      app.add_option("--set", *sets, "override one setting: KEY=VALUE (repeatable), e.g. --set batch_size=32");
      app.add_option("--epochs", *epochs, "epochs (same as --set epochs=N)");
      app.add_option("--device", o->device, "cpu | cuda | cuda:N")->capture_default_str();
      app.add_option("--seed", o->seed, "random seed")->capture_default_str();
      app.add_option("--limit-train", o->limit_train, "use only the first N training windows");
      app.add_option("--limit-val", o->limit_val, "use only the first N validation windows");
      app.add_option("--workers", o->workers, "data loader threads")->capture_default_str();
      app.add_option("--threads", *threads, "CPU threads (0 = all cores)");
      app.add_flag("--fixed-leaky-slope", *fixed_slope,
                   "same as --set linear_leaky_slope=0.2 (default: the published 1.0, quirk fgd_leaky_slope1)");
      app.add_flag("--train-iter-embed", *iter_embed,
                   "EmbeddingNet: train.py's train_iter_embed loss, without the frame-difference term (same as --set "
                   "pose_diff_loss=false; default: train_feature_extractor.py's, with it)");
      app.add_flag("--config-help", *config_help, "list the config keys with their defaults and exit");
      app.add_flag("--no-progress", *no_progress, "no progress bar");
      app.add_flag("-q,--quiet", o->quiet, "only the final summary line");
      add_dist_options(app, *dist);
      return [o, config, sets, epochs, fixed_slope, threads, no_progress, config_help, dist, dataset, iter_embed]() {
        if (*config_help) {
          std::fputs(config_fields_help<AeConfig>().c_str(), stdout);
          return 0;
        }
        require(!o->data_dir.empty(), "--data", "no dataset given");
        require(!o->out_dir.empty(), "--out", "no output folder given");
        if (int code = 0; maybe_launch(*dist, &code)) return code;
        use_cores(*threads);
        train::AeTrainOptions opt = *o;
        opt.dist = {dist->backend, dist->timeout, dist->sync_bn};
        if (!config->empty()) {
          opt.config = load_config_yaml<AeConfig>(*config);
          opt.config_source = *config;
        }
        if (!dataset->empty()) {
          apply_config_override(opt.config, "dataset=" + *dataset, "--dataset");
          if (opt.config_source.empty()) opt.config_source = "--dataset";  // checked against the data's skeleton
        }
        if (*fixed_slope) apply_config_override(opt.config, "linear_leaky_slope=0.2", "--fixed-leaky-slope");
        if (*iter_embed) apply_config_override(opt.config, "pose_diff_loss=false", "--train-iter-embed");
        if (*epochs >= 0) apply_config_override(opt.config, "epochs=" + std::to_string(*epochs), "--epochs");
        for (const auto& kv : *sets) apply_config_override(opt.config, kv, "--set");
        opt.progress = !*no_progress && !opt.quiet;
        auto s = train::run_ae_training(opt);
        if (s.rank == 0) std::printf("%s\n", s.line().c_str());
        return 0;
      };
    });

}  // namespace
}  // namespace ha2g::cli
