// Training loops (see trainer.h): the published train_epochs schedule for HA2G — validate, keep best and
// periodic checkpoints, train one epoch — plus resume state and JSON-lines metrics; and MotionAE training.
#include "train/trainer.h"

#include <ATen/CPUGeneratorImpl.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"
#include "common/runtime.h"
#include "common/seeds.h"
#include "data/loader.h"
#include "eval/evaluator.h"
#include "eval/metrics.h"
#include "modelfile/model_file.h"
#include "model/discriminator.h"
#include "model/motion_ae.h"
#include "model/ha2g_model.h"
#include "skeleton/skeleton.h"
#include "text/embeddings.h"
#include "train/checkpoint.h"
#include "train/losses.h"
#include "train/train_step.h"

namespace ha2g::train {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string fmt(double v, int prec = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

// JSON numbers must be finite; NaN/inf become null so every line stays parseable.
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Fills the dataset-dependent sizes and checks the config against the dataset.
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

// The skeleton for the physical loss: the mean direction the data was normalized with (config value,
// else the dataset's), the published angle statistics.
Skeleton loss_skeleton(const ModelConfig& cfg, const data::Dataset& ds) {
  Skeleton sk = ds.skeleton();
  if (!cfg.mean_dir_vec.empty()) {
    require(int64_t(cfg.mean_dir_vec.size()) == sk.pose_dim(), "config", "mean_dir_vec has the wrong length");
    sk.mean_dir_vec = cfg.mean_dir_vec;
  } else if (int64_t(ds.meta().norm_mean_dir_vec.size()) == sk.pose_dim()) {
    sk.mean_dir_vec = ds.meta().norm_mean_dir_vec;
  }
  return sk;
}

StepInputs batch_inputs(const data::Batch& b, torch::Device dev) {
  StepInputs in;
  in.spec = b.mel.to(dev);
  in.text = b.words.to(dev);
  in.target = b.poses.to(dev);
  in.vid = b.speaker.to(dev);
  return in;
}

struct ValResult {
  double l1 = NAN, huber = NAN, fgd = -1;
  int64_t n = 0;
};

// Published evaluate_testset: the evaluation protocol's window generation (eval::generate_eval_batch: a
// random speaker per sample, ε by quirks.eps_in_eval), L1 of the final level over all frames, the
// reconstruction sum, FGD of the autoencoder latents when `ae` is given. Drawn from the validation stream of
// (seed, epoch), so validation is reproducible and leaves the training random stream alone.
ValResult validate(HA2GModel& model, data::Loader& loader, uint64_t seed, int64_t epoch, torch::Device dev,
                   MotionAE* ae) {
  const ModelConfig& cfg = model->config();
  model->eval();
  torch::NoGradGuard ng;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(seed, SeedStream::kValidation, uint64_t(epoch)));
  ValResult v;
  double l1 = 0, huber = 0;
  std::vector<torch::Tensor> real_f, gen_f;
  loader.start_epoch(0);
  while (auto b = loader.next()) {
    const int64_t bs = b->size();
    const torch::Tensor target = b->poses.to(dev);
    const WindowOutput w = eval::generate_eval_batch(model, *b, gen, cfg.quirks, -1, dev);
    l1 += torch::l1_loss(w.final_out(), target).item<double>() * double(bs);
    std::vector<torch::Tensor> tg;
    for (int k = 0; k < model->n_levels(); ++k) tg.push_back(level_target(cfg, k, target));
    huber += reconstruction_loss(w.cascade.out, tg, cfg.huber_beta).item<double>() * double(bs);
    if (ae) {
      real_f.push_back((*ae)->encode(target).to(torch::kCPU));
      gen_f.push_back((*ae)->encode(w.final_out()).to(torch::kCPU));
    }
    v.n += bs;
  }
  if (v.n > 0) {
    v.l1 = l1 / double(v.n);
    v.huber = huber / double(v.n);
    if (ae && v.n >= 2) v.fgd = eval::frechet_distance(torch::cat(gen_f), torch::cat(real_f)).value;
  }
  model->train();
  return v;
}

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

void append_line(const std::string& path, const nlohmann::json& j) {
  std::ofstream f(path, std::ios::app);
  require(bool(f), path, "cannot open for appending");
  f << j.dump() << "\n";
  f.flush();
  require(bool(f), path, "write failed");
}

std::string running_text(const std::map<std::string, double>& sums, int64_t n, double total) {
  if (n == 0) return "";
  std::string s = "loss " + fmt(total / double(n));
  for (const char* k : {"loss", "gen", "dis", "phy"}) {
    auto it = sums.find(k);
    if (it != sums.end()) s += std::string(" ") + (std::string(k) == "loss" ? "rec" : k) + " " + fmt(it->second / double(n), 3);
  }
  return s;
}

std::vector<NamedOptimizer> named_optimizers(HA2GModel& model, Optimizers& o) {
  std::vector<NamedOptimizer> v;
  for (int k = 0; k < model->n_levels(); ++k)
    v.push_back({"g" + std::to_string(k + 1), o.gen[size_t(k)].get(), model->generator(k).get(), {}});
  NamedOptimizer a{"audio", o.audio.get(), model->audio.get(), {}};
  if (model->identity) a.extra_modules.push_back(model->identity.get());
  v.push_back(a);
  v.push_back({"text", o.text.get(), model->text.get(), {}});
  v.push_back({"dis", o.dis.get(), model->dis.get(), {}});
  return v;
}

}  // namespace

std::string TrainSummary::line() const {
  std::string s = "train: " + std::to_string(epochs_run) + " epoch(s) (" + std::to_string(first_epoch) + ".." +
                  std::to_string(last_epoch) + ") in " + format_duration(seconds) + "; val loss " + fmt(first_val_loss) +
                  " -> " + fmt(final_val_loss);
  if (final_val_fgd >= 0) s += ", FGD " + fmt(final_val_fgd);
  s += "; best " + best_metric_name + " " + fmt(best_metric) + " at epoch " + std::to_string(best_epoch);
  if (!best_path.empty()) s += " (" + best_path + ")";
  return s;
}

TrainSummary run_training(const TrainOptions& o) {
  const auto t_start = Clock::now();
  require(!o.data_dir.empty(), "--data", "no dataset given");
  require(!o.out_dir.empty(), "--out", "no output folder given");
  auto ds = data::Dataset::open(o.data_dir);
  ModelConfig cfg0 = o.config;
  if (o.epochs >= 0) cfg0.epochs = o.epochs;
  const ModelConfig cfg = finalize_config(cfg0, *ds, o.config_source.empty() ? "config" : o.config_source);
  const Skeleton sk = loss_skeleton(cfg, *ds);
  const uint64_t seed = uint64_t(o.seed >= 0 ? o.seed : (cfg.random_seed >= 0 ? cfg.random_seed : 0));
  const torch::Device dev = parse_device(o.device);
  ensure_dir(o.out_dir);
  const std::string last_path = (fs::path(o.out_dir) / "last.safetensors").string();
  const std::string best_path = (fs::path(o.out_dir) / "best.safetensors").string();
  const std::string metrics_path = (fs::path(o.out_dir) / "metrics.jsonl").string();
  std::error_code ec;
  // Crash safety: a killed run leaves its last complete state (atomic writes) and at most hidden temporaries,
  // removed here. A run killed before its first state was saved resumes from epoch 0.
  const bool have_state = fs::exists(last_path, ec) || fs::exists(previous_state_path(last_path), ec);
  const bool started = fs::exists(metrics_path, ec) || fs::exists(fs::path(o.out_dir) / "config.yml", ec);
  if (o.resume)
    require(have_state || started, last_path, "nothing to resume (no training state in " + o.out_dir + ")");
  else
    require(!have_state, o.out_dir,
            "already holds a training run (last.safetensors): pass --resume to continue it or choose another --out");
  if (int n = remove_stale_temps(o.out_dir); n > 0 && !o.quiet)
    std::fprintf(stderr, "train: removed %d temporary file(s) left by an interrupted run\n", n);

  torch::manual_seed(seed);
  HA2GModel model(cfg);
  {
    // Every text encoder starts from the same word vectors (published: one pre-trained matrix).
    EmbeddingReport rep;
    auto emb = load_word_embeddings(cfg.wordembed_path, ds->meta().words, cfg.wordembed_dim, seed, &rep);
    torch::NoGradGuard ng;
    for (int k = 0; k < model->n_levels(); ++k)
      if (model->generator(k)->text_encoder) model->generator(k)->text_encoder->embedding->weight.copy_(emb);
    model->text->embedding->weight.copy_(emb);
    if (!o.quiet) std::fprintf(stderr, "train: word embeddings: %s\n", rep.summary().c_str());
  }
  model->to(dev);
  model->train();
  Optimizers opt = make_optimizers(model, cfg);
  auto named = named_optimizers(model, opt);

  TrainState st;
  st.best_metric_name = o.ae_path.empty() ? "val_loss" : "fgd";
  if (o.resume && have_state) {
    std::string used;
    std::vector<std::string> passed_over;
    st = resume_train_state(last_path, *model, named, &used, &passed_over);
    model->train();
    for (const auto& n : passed_over) std::fprintf(stderr, "train: warning: %s; using %s\n", n.c_str(), used.c_str());
    if (!o.quiet)
      std::fprintf(stderr, "train: resuming %s at epoch %lld\n", o.out_dir.c_str(), (long long)st.next_epoch);
  } else if (o.resume && !o.quiet) {
    std::fprintf(stderr, "train: resuming %s at epoch 0 (it was stopped before its first state was saved)\n", o.out_dir.c_str());
  }

  MotionAE ae{nullptr};
  if (!o.ae_path.empty()) {
    ae = load_fgd_net_file(o.ae_path, dev);
    ae->eval();
    require(ae->options.pose_dim() == cfg.pose_dim, o.ae_path, "autoencoder pose_dim differs from the model's");
  }

  const int workers = o.workers >= 0 ? o.workers : int(cfg.loader_workers);
  data::LoaderOptions lo;
  lo.split = "train";
  lo.batch_size = cfg.batch_size;
  lo.seed = seed;
  lo.workers = workers;
  lo.limit = o.limit_train;
  data::Loader train_loader(ds, lo);
  require(train_loader.num_batches() > 0, o.data_dir,
          "the training split has " + std::to_string(train_loader.num_samples()) + " windows, fewer than one batch of " +
              std::to_string(cfg.batch_size));
  data::LoaderOptions vo = lo;
  vo.split = "val";
  vo.shuffle = false;
  vo.limit = o.limit_val;
  int64_t n_val = o.limit_val > 0 ? std::min(o.limit_val, ds->size("val")) : ds->size("val");
  if (n_val < 2) {
    // No usable validation split: validate on the training windows rather than not at all.
    if (!o.quiet) std::fprintf(stderr, "train: warning: validation split has %lld windows; validating on training windows\n", (long long)n_val);
    vo.split = "train";
    vo.limit = o.limit_val > 0 ? o.limit_val : 0;
    n_val = vo.limit > 0 ? std::min(vo.limit, ds->size("train")) : ds->size("train");
  }
  // Published validation uses the training batch size and drops the tail; a split smaller than one batch
  // is validated as one smaller batch instead of not at all.
  vo.batch_size = std::max<int64_t>(2, std::min<int64_t>(cfg.batch_size, n_val));
  data::Loader val_loader(ds, vo);

  if (o.resume)
    trim_metrics(metrics_path, st.next_epoch);
  else
    write_bytes_atomic(metrics_path, "");
  write_bytes_atomic((fs::path(o.out_dir) / "config.yml").string(), config_to_yaml(cfg));

  ModelFileInfo info;
  info.words = ds->meta().words.words();
  info.speakers = ds->meta().speakers.words();
  info.mean_dir_vec = sk.mean_dir_vec;
  info.mean_pose = ds->meta().norm_mean_pose;
  info.hint = "trained with ha2g train on " + o.data_dir;
  auto save_model = [&](const std::string& path, int64_t epoch, const ValResult& v) {
    ModelFileInfo i = info;
    i.training = {{"epoch", epoch}, {"val_loss", num(v.l1)}, {"val_fgd", num(v.fgd)}, {"dataset", o.data_dir},
                  {"seed", seed}, {"config_source", o.config_source}};
    save_model_file(path, model, i);
  };

  TrainSummary sum;
  sum.first_epoch = st.next_epoch;
  sum.best_metric_name = st.best_metric_name;
  sum.last_path = last_path;
  auto consider_best = [&](const ValResult& v, int64_t epoch) {
    double metric = o.ae_path.empty() ? v.l1 : v.fgd;
    if (std::isfinite(metric) && metric < st.best_metric) {
      st.best_metric = metric;
      st.best_epoch = epoch;
      save_model(best_path, epoch, v);
      return true;
    }
    return false;
  };

  bool first = true;
  for (int64_t epoch = st.next_epoch; epoch < cfg.epochs; ++epoch) {
    const auto t_epoch = Clock::now();
    ValResult v = validate(model, val_loader, seed, epoch, dev, ae ? &ae : nullptr);
    if (first) sum.first_val_loss = v.l1;
    first = false;
    bool best = consider_best(v, epoch);
    if (cfg.checkpoint_every > 0 && epoch > 0 && epoch % cfg.checkpoint_every == 0) {
      char name[64];
      std::snprintf(name, sizeof name, "checkpoint_%03lld.safetensors", (long long)epoch);
      save_model((fs::path(o.out_dir) / name).string(), epoch, v);
    }

    model->train();
    train_loader.start_epoch(epoch);
    Progress bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), train_loader.num_batches(),
                 o.progress);
    std::map<std::string, double> sums;
    double total = 0;
    int64_t iters = 0;
    StepOptions so;
    so.epoch = epoch;
    so.skeleton = &sk;
    while (auto b = train_loader.next()) {
      StepResult r = train_step(model, opt, batch_inputs(*b, dev), so);
      for (const auto& [k, x] : r.ret) sums[k] += x;
      total += r.total.item<double>();
      ++iters;
      bar.step(1, running_text(sums, iters, total));
    }
    bar.finish(running_text(sums, iters, total));

    EpochMetrics m;
    m.epoch = epoch;
    m.train_loss = iters ? total / double(iters) : NAN;
    m.val_loss = v.l1;
    m.val_huber = v.huber;
    m.val_fgd = v.fgd;
    for (const auto& [k, x] : sums) m.terms[k] = x / double(std::max<int64_t>(1, iters));
    m.seconds = seconds_since(t_epoch);
    nlohmann::json j = {{"epoch", epoch},         {"train_loss", num(m.train_loss)}, {"val_loss", num(m.val_loss)},
                        {"val_huber", num(m.val_huber)}, {"iterations", iters},        {"seconds", m.seconds},
                        {"best", best},           {"d_step", epoch > cfg.loss_warmup && cfg.loss_gan_weight > 0}};
    if (m.val_fgd >= 0) j["val_fgd"] = num(m.val_fgd);
    for (const auto& [k, x] : m.terms) j["train_" + k] = num(x);
    append_line(metrics_path, j);
    st.next_epoch = epoch + 1;
    st.extra = {{"config", config_to_json(cfg)}, {"dataset", o.data_dir}, {"seed", seed}};
    save_train_state(last_path, *model, named, st);
    sum.epochs.push_back(m);
    ++sum.epochs_run;
    sum.last_epoch = epoch;
    if (!o.quiet)
      std::fprintf(stderr, "epoch %lld: train loss %s, val loss %s%s, %s\n", (long long)epoch, fmt(m.train_loss).c_str(),
                   fmt(m.val_loss).c_str(), m.val_fgd >= 0 ? (", FGD " + fmt(m.val_fgd)).c_str() : "",
                   format_duration(m.seconds).c_str());
  }

  // Ours: one more validation after the last epoch, so the final weights are measured (and can be best).
  ValResult v = validate(model, val_loader, seed, cfg.epochs, dev, ae ? &ae : nullptr);
  if (first) sum.first_val_loss = v.l1;
  consider_best(v, cfg.epochs);
  sum.final_val_loss = v.l1;
  sum.final_val_fgd = v.fgd;
  nlohmann::json fj = {{"final", true}, {"epoch", cfg.epochs}, {"val_loss", num(v.l1)}, {"val_huber", num(v.huber)},
                       {"best_metric", num(st.best_metric)}, {"best_metric_name", st.best_metric_name},
                       {"best_epoch", st.best_epoch}};
  if (v.fgd >= 0) fj["val_fgd"] = num(v.fgd);
  append_line(metrics_path, fj);
  sum.best_metric = st.best_metric;
  sum.best_epoch = st.best_epoch;
  sum.best_metric_name = st.best_metric_name;
  if (fs::exists(best_path, ec)) sum.best_path = best_path;
  sum.seconds = seconds_since(t_start);
  return sum;
}

// ---- motion autoencoder ---------------------------------------------------------------------------

std::string AeTrainSummary::line() const {
  return "train-ae: " + std::to_string(epochs_run) + " epoch(s) in " + format_duration(seconds) + "; val loss " +
         fmt(first_val_loss) + " -> " + fmt(final_val_loss) + "; best " + fmt(best_val_loss) + " at epoch " +
         std::to_string(best_epoch) + (best_path.empty() ? "" : " (" + best_path + ")");
}

AeTrainSummary run_ae_training(const AeTrainOptions& o) {
  const auto t_start = Clock::now();
  require(!o.data_dir.empty(), "--data", "no dataset given");
  require(!o.out_dir.empty(), "--out", "no output folder given");
  auto ds = data::Dataset::open(o.data_dir);
  AeConfig cfg = o.config;
  const std::string where = o.config_source.empty() ? "train-ae config" : o.config_source;
  if (o.config_source.empty()) cfg.dataset = ds->skeleton().name;
  validate_config(cfg, where);
  resolve_config(cfg);
  require(cfg.dataset == ds->skeleton().name, where,
          "config dataset '" + cfg.dataset + "' does not match the data's skeleton '" + ds->skeleton().name + "'");
  require(cfg.batch_size >= 2, where, "batch_size must be ≥ 2 (BatchNorm batch statistics)");
  const torch::Device dev = parse_device(o.device);
  ensure_dir(o.out_dir);
  torch::manual_seed(o.seed);
  MotionAE ae(MotionAEOptions(cfg.pose_dim).latent_dim(cfg.latent_dim).linear_leaky_slope(cfg.linear_leaky_slope));
  ae->to(dev);
  torch::optim::Adam adam(ae->parameters(), torch::optim::AdamOptions(cfg.learning_rate)
                                                .betas({cfg.adam_beta1, cfg.adam_beta2})
                                                .eps(1e-8));

  data::LoaderOptions lo;
  lo.split = "train";
  lo.batch_size = cfg.batch_size;
  lo.seed = uint64_t(o.seed);
  lo.workers = o.workers;
  lo.limit = o.limit_train;
  data::Loader train_loader(ds, lo);
  require(train_loader.num_batches() > 0, o.data_dir, "the training split has fewer windows than one batch");
  data::LoaderOptions vo = lo;
  vo.split = ds->size("val") >= 2 ? "val" : "train";
  vo.shuffle = false;
  vo.limit = o.limit_val;
  int64_t n_val = vo.limit > 0 ? std::min(vo.limit, ds->size(vo.split)) : ds->size(vo.split);
  vo.batch_size = std::max<int64_t>(2, std::min<int64_t>(cfg.batch_size, n_val));
  data::Loader val_loader(ds, vo);

  const std::string best_path = (fs::path(o.out_dir) / "fgd_net.safetensors").string();
  const std::string last_path = (fs::path(o.out_dir) / "fgd_net_last.safetensors").string();
  const std::string metrics_path = (fs::path(o.out_dir) / "metrics_ae.jsonl").string();
  write_bytes_atomic(metrics_path, "");

  auto val_loss = [&]() {
    ae->eval();
    torch::NoGradGuard ng;
    double s = 0;
    int64_t n = 0;
    val_loader.start_epoch(0);
    while (auto b = val_loader.next()) {
      auto x = b->poses.to(dev);
      s += autoencoder_loss(ae->forward(x).recon, x, cfg.cos_weight).loss.item<double>();  // summed over the batch
      n += b->size();
    }
    ae->train();
    return n ? s / double(n) : NAN;
  };

  AeTrainSummary sum;
  sum.best_val_loss = INFINITY;
  sum.first_val_loss = val_loss();
  nlohmann::json base_info = {{"dataset", o.data_dir}, {"seed", o.seed}, {"trained_by", "ha2g train-ae"}, {"config", config_json(cfg)}};
  for (int64_t epoch = 0; epoch < cfg.epochs; ++epoch) {
    const auto t_epoch = Clock::now();
    // StepLR(step_size, gamma) stepped once per epoch.
    const double lr = cfg.learning_rate * std::pow(cfg.lr_gamma, double(epoch / cfg.lr_step_epochs));
    static_cast<torch::optim::AdamOptions&>(adam.param_groups()[0].options()).lr(lr);
    ae->train();
    train_loader.start_epoch(epoch);
    Progress bar("ae epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), train_loader.num_batches(),
                 o.progress);
    double s = 0;
    int64_t n = 0;
    while (auto b = train_loader.next()) {
      auto x = b->poses.to(dev);
      adam.zero_grad();
      auto t = autoencoder_loss(ae->forward(x).recon, x, cfg.cos_weight);
      require(torch::isfinite(t.loss).item<bool>(), "train-ae", "loss is not finite (diverged or bad data)");
      t.loss.backward();
      adam.step();
      s += t.loss.item<double>();
      n += b->size();
      bar.step(1, "loss " + fmt(s / double(n)));
    }
    bar.finish("loss " + fmt(n ? s / double(n) : NAN));
    double v = val_loss();
    bool best = std::isfinite(v) && v < sum.best_val_loss;
    nlohmann::json info = base_info;
    info["epoch"] = epoch + 1;
    info["val_loss"] = num(v);
    if (best) {
      sum.best_val_loss = v;
      sum.best_epoch = epoch;
      save_fgd_net_file(best_path, ae, info);
      sum.best_path = best_path;
    }
    save_fgd_net_file(last_path, ae, info);
    append_line(metrics_path, {{"epoch", epoch}, {"train_loss", num(n ? s / double(n) : NAN)}, {"val_loss", num(v)},
                               {"lr", lr}, {"best", best}, {"seconds", seconds_since(t_epoch)}});
    sum.final_val_loss = v;
    ++sum.epochs_run;
    if (!o.quiet)
      std::fprintf(stderr, "ae epoch %lld: train loss %s, val loss %s\n", (long long)epoch, fmt(n ? s / double(n) : NAN).c_str(),
                   fmt(v).c_str());
  }
  if (sum.epochs_run == 0) sum.final_val_loss = sum.first_val_loss;
  sum.last_path = last_path;
  sum.seconds = seconds_since(t_start);
  return sum;
}

}  // namespace ha2g::train
