// The training loops' shared pieces (see trainer_common.h).
#include "train/trainer_common.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"
#include "common/runtime.h"
#include "skeleton/skeleton.h"
#include "train/checkpoint.h"

namespace ha2g::train::detail {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string fmt(double v, int prec) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

ModelConfig finalize_config(ModelConfig cfg, const data::Dataset& ds, const std::string& where) {
  const auto& meta = ds.meta();
  require(config_skeleton(cfg).name == ds.skeleton().name, where,
          "config dataset '" + cfg.dataset + "' does not match the data's skeleton '" + ds.skeleton().name + "'");
  const int64_t nw = meta.words.size(), ns = meta.speakers.size();
  if (cfg.n_words == 0) cfg.n_words = nw;
  if (cfg.n_speakers == 0) cfg.n_speakers = ns;
  require(cfg.n_words == nw, where,
          "n_words " + std::to_string(cfg.n_words) + " differs from the dataset vocabulary (" + std::to_string(nw) + ")");
  require(cfg.n_speakers == ns, where,
          "n_speakers " + std::to_string(cfg.n_speakers) + " differs from the dataset's speakers (" + std::to_string(ns) + ")");
  resolve_config(cfg);
  validate_config(cfg, where);
  return cfg;
}

namespace {
// Keeps the metrics lines of epochs before `next_epoch` (a resumed run rewrites what follows).
void trim_metrics(const std::string& path, int64_t next_epoch) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  std::string text = read_file(path, size_t(1) << 30);
  std::istringstream is(text);
  std::string line, kept;
  while (std::getline(is, line)) {
    if (line.empty()) continue;
    try {
      auto j = nlohmann::json::parse(line);
      if (j.contains("final")) continue;
      if (j.value("epoch", int64_t(1) << 60) < next_epoch) kept += line + "\n";
    } catch (...) {
      // A torn last line from a crash: drop it.
    }
  }
  write_bytes_atomic(path, kept);
}
}  // namespace

void append_line(const std::string& path, const nlohmann::json& j) {
  std::ofstream f(path, std::ios::app);
  require(bool(f), path, "cannot open for appending");
  f << j.dump() << "\n";
  f.flush();
  require(bool(f), path, "write failed");
}

void require_paths(const TrainOptions& o) {
  require(!o.data_dir.empty(), "--data", "no dataset given");
  require(!o.out_dir.empty(), "--out", "no output folder given");
}

RunPaths prepare_run_dir(const TrainOptions& o, bool create) {
  if (create) ensure_dir(o.out_dir);
  RunPaths p;
  p.last = (fs::path(o.out_dir) / "last.safetensors").string();
  p.best = (fs::path(o.out_dir) / "best.safetensors").string();
  p.metrics = (fs::path(o.out_dir) / "metrics.jsonl").string();
  std::error_code ec;
  p.have_state = fs::exists(p.last, ec) || fs::exists(previous_state_path(p.last), ec);
  const bool started = fs::exists(p.metrics, ec) || fs::exists(fs::path(o.out_dir) / "config.yml", ec);
  if (o.resume)
    require(p.have_state || started, p.last, "nothing to resume (no training state in " + o.out_dir + ")");
  else
    require(!p.have_state, o.out_dir,
            "already holds a training run (last.safetensors): pass --resume to continue it or choose another --out");
  if (int n = create ? remove_stale_temps(o.out_dir) : 0; n > 0 && !o.quiet)
    std::fprintf(stderr, "train: removed %d temporary file(s) left by an interrupted run\n", n);
  return p;
}

void start_metrics(const TrainOptions& o, const RunPaths& p, int64_t next_epoch, const ModelConfig& cfg) {
  if (o.resume)
    trim_metrics(p.metrics, next_epoch);
  else
    write_bytes_atomic(p.metrics, "");
  write_bytes_atomic((fs::path(o.out_dir) / "config.yml").string(), config_to_yaml(cfg));
}

Loaders make_loaders(const std::shared_ptr<const data::Dataset>& ds, const ModelConfig& cfg, const TrainOptions& o,
                     uint64_t seed, int rank, int world) {
  const int workers = o.workers >= 0 ? o.workers : int(cfg.loader_workers);
  data::LoaderOptions lo;
  lo.split = "train";
  lo.batch_size = cfg.batch_size;
  lo.seed = seed;
  lo.workers = workers;
  lo.limit = o.limit_train;
  lo.rank = rank;
  lo.world_size = world;
  const int64_t global_batch = cfg.batch_size * world;
  Loaders l;
  l.train = std::make_unique<data::Loader>(ds, lo);
  require(l.train->num_batches() > 0, o.data_dir,
          "the training split has " + std::to_string(l.train->num_samples()) + " windows, fewer than one batch of " +
              std::to_string(global_batch) + (world > 1 ? " (batch_size × processes)" : ""));
  data::LoaderOptions vo = lo;
  vo.split = "val";
  vo.shuffle = false;
  vo.limit = o.limit_val;
  int64_t n_val = o.limit_val > 0 ? std::min(o.limit_val, ds->size("val")) : ds->size("val");
  if (n_val < 2 * world) {
    // No usable validation split: validate on the training windows rather than not at all.
    if (!o.quiet) std::fprintf(stderr, "train: warning: validation split has %lld windows; validating on training windows\n", (long long)n_val);
    vo.split = "train";
    vo.limit = o.limit_val > 0 ? o.limit_val : 0;
    n_val = vo.limit > 0 ? std::min(vo.limit, ds->size("train")) : ds->size("train");
  }
  // Published validation uses the training batch size and drops the tail; a split smaller than one batch
  // is validated as one smaller batch instead of not at all.
  vo.batch_size = std::max<int64_t>(world > 1 ? 1 : 2, std::min<int64_t>(cfg.batch_size, n_val / world));
  l.val = std::make_unique<data::Loader>(ds, vo);
  return l;
}

void log_epoch(const TrainOptions& o, const EpochMetrics& m) {
  if (o.quiet) return;
  std::fprintf(stderr, "epoch %lld: train loss %s, val loss %s%s, %s\n", (long long)m.epoch, fmt(m.train_loss).c_str(),
               fmt(m.val_loss).c_str(), m.val_fgd >= 0 ? (", FGD " + fmt(m.val_fgd)).c_str() : "",
               format_duration(m.seconds).c_str());
}

}  // namespace ha2g::train::detail
