// Training loops (see trainer.h): the published train_epochs schedule for HA2G — validate, keep best and
// periodic checkpoints, train one epoch — plus resume state and JSON-lines metrics; and MotionAE training.
#include "train/trainer.h"

#include <ATen/CPUGeneratorImpl.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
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
#include "train/train_baseline.h"
#include "train/trainer_common.h"

namespace ha2g::train {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace detail;

namespace {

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

// One validation batch generated: the final windows and, for HA2G, the reconstruction sum over its levels.
struct ValOutput {
  torch::Tensor out;
  double huber = NAN;
};
using ValFn = std::function<ValOutput(const data::Batch&, at::Generator&)>;

// Published evaluate_testset: each network's evaluation call on the validation windows (`gen_fn`), L1 over
// all frames, the reconstruction sum where there is one, FGD of the autoencoder latents when `ae` is given.
// Drawn from the validation stream of (seed, epoch), so validation is reproducible and leaves the training
// random stream alone.
ValResult validate(torch::nn::Module& net, data::Loader& loader, uint64_t seed, int64_t epoch, torch::Device dev,
                   MotionAE* ae, const ValFn& gen_fn) {
  net.eval();
  torch::NoGradGuard ng;
  at::Generator gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(seed, SeedStream::kValidation, uint64_t(epoch)));
  ValResult v;
  double l1 = 0, huber = 0;
  std::vector<torch::Tensor> real_f, gen_f;
  loader.start_epoch(0);
  while (auto b = loader.next()) {
    const int64_t bs = b->size();
    const torch::Tensor target = b->poses.to(dev);
    const ValOutput w = gen_fn(*b, gen);
    l1 += torch::l1_loss(w.out, target).item<double>() * double(bs);
    huber += w.huber * double(bs);
    if (ae) {
      real_f.push_back((*ae)->encode(target).to(torch::kCPU));
      gen_f.push_back((*ae)->encode(w.out).to(torch::kCPU));
    }
    v.n += bs;
  }
  if (v.n > 0) {
    v.l1 = l1 / double(v.n);
    v.huber = huber / double(v.n);
    if (ae && v.n >= 2) v.fgd = eval::frechet_distance(torch::cat(gen_f), torch::cat(real_f)).value;
  }
  net.train();
  return v;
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

// What the loop needs of one network (HA2G or a baseline): its whole state, its optimizers, its evaluation
// call, one training iteration (the published ret dict and the total loss) and its model file.
struct LoopNet {
  torch::nn::Module* module = nullptr;
  std::vector<NamedOptimizer> named;
  ValFn validate;
  std::function<std::pair<std::map<std::string, double>, double>(const data::Batch&, int64_t epoch)> step;
  std::function<void(const std::string&, const ModelFileInfo&)> save;
};

// The published train_epochs schedule around any network: validate, keep best and periodic checkpoints,
// train one epoch, save the resume state; metrics.jsonl.
TrainSummary run_loop(const TrainOptions& o, const std::shared_ptr<const data::Dataset>& ds, const ModelConfig& cfg,
                      const Skeleton& sk, uint64_t seed, torch::Device dev, const RunPaths& paths, LoopNet& net,
                      Clock::time_point t_start) {
  const std::string &last_path = paths.last, &best_path = paths.best, &metrics_path = paths.metrics;
  std::error_code ec;
  TrainState st;
  st.best_metric_name = o.ae_path.empty() ? "val_loss" : "fgd";
  if (o.resume && paths.have_state) {
    std::string used;
    std::vector<std::string> passed_over;
    st = resume_train_state(last_path, *net.module, net.named, &used, &passed_over);
    net.module->train();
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
    require(ae->options.pose_dim() == config_pose_dim(cfg), o.ae_path, "autoencoder pose_dim differs from the model's");
  }

  Loaders loaders = make_loaders(ds, cfg, o, seed);
  data::Loader &train_loader = *loaders.train, &val_loader = *loaders.val;
  start_metrics(o, paths, st.next_epoch, cfg);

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
    net.save(path, i);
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
    ValResult v = validate(*net.module, val_loader, seed, epoch, dev, ae ? &ae : nullptr, net.validate);
    if (first) sum.first_val_loss = v.l1;
    first = false;
    bool best = consider_best(v, epoch);
    if (cfg.checkpoint_every > 0 && epoch > 0 && epoch % cfg.checkpoint_every == 0) {
      char name[64];
      std::snprintf(name, sizeof name, "checkpoint_%03lld.safetensors", (long long)epoch);
      save_model((fs::path(o.out_dir) / name).string(), epoch, v);
    }

    net.module->train();
    train_loader.start_epoch(epoch);
    Progress bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), train_loader.num_batches(),
                 o.progress);
    std::map<std::string, double> sums;
    double total = 0;
    int64_t iters = 0;
    while (auto b = train_loader.next()) {
      auto [ret, t] = net.step(*b, epoch);
      for (const auto& [k, x] : ret) sums[k] += x;
      total += t;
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
    save_train_state(last_path, *net.module, net.named, st);
    sum.epochs.push_back(m);
    ++sum.epochs_run;
    sum.last_epoch = epoch;
    log_epoch(o, m);
  }

  // Ours: one more validation after the last epoch, so the final weights are measured (and can be best).
  ValResult v = validate(*net.module, val_loader, seed, cfg.epochs, dev, ae ? &ae : nullptr, net.validate);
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

TrainSummary run_training(const TrainOptions& o) {
  const auto t_start = Clock::now();
  require_paths(o);
  auto ds = data::Dataset::open(o.data_dir);
  ModelConfig cfg0 = o.config;
  if (o.epochs >= 0) cfg0.epochs = o.epochs;
  const ModelConfig cfg = finalize_config(cfg0, *ds, o.config_source.empty() ? "config" : o.config_source);
  const Skeleton sk = loss_skeleton(cfg, *ds);
  const uint64_t seed = uint64_t(o.seed >= 0 ? o.seed : (cfg.random_seed >= 0 ? cfg.random_seed : 0));
  const torch::Device dev = parse_device(o.device);
  const RunPaths paths = prepare_run_dir(o);
  torch::manual_seed(seed);
  // Every text encoder starts from the same word vectors (published: one pre-trained matrix).
  EmbeddingReport rep;
  auto emb = load_word_embeddings(cfg.wordembed_path, ds->meta().words, cfg.wordembed_dim, seed, &rep);
  if (!o.quiet) std::fprintf(stderr, "train: word embeddings: %s\n", rep.summary().c_str());
  LoopNet net;

  if (cfg.model != ModelKind::kHierarchy) {
    BaselineModel model(cfg);
    set_word_embeddings(model, emb);
    model->to(dev);
    model->train();
    auto opt = std::make_shared<BaselineOptimizers>(make_baseline_optimizers(model, cfg));
    net.module = model.get();
    net.named = opt->named(model);
    net.validate = [model, dev](const data::Batch& b, at::Generator& g) mutable {
      return ValOutput{eval::generate_baseline_eval_batch(model, b, g, -1, dev)};
    };
    net.step = [model, opt, dev](const data::Batch& b, int64_t epoch) mutable {
      auto r = baseline_train_step(model, *opt, b, epoch, dev);
      return std::make_pair(r.ret, r.total);
    };
    net.save = [model](const std::string& path, const ModelFileInfo& i) mutable { save_baseline_file(path, model, i); };
    return run_loop(o, ds, cfg, sk, seed, dev, paths, net, t_start);
  }

  HA2GModel model(cfg);
  {
    torch::NoGradGuard ng;
    for (int k = 0; k < model->n_levels(); ++k)
      if (model->generator(k)->text_encoder) model->generator(k)->text_encoder->embedding->weight.copy_(emb);
    model->text->embedding->weight.copy_(emb);
  }
  model->to(dev);
  model->train();
  auto opt = std::make_shared<Optimizers>(make_optimizers(model, cfg));
  net.module = model.get();
  net.named = named_optimizers(model, *opt);
  net.validate = [model, dev](const data::Batch& b, at::Generator& g) mutable {
    const ModelConfig& c = model->config();
    const WindowOutput w = eval::generate_eval_batch(model, b, g, c.quirks, -1, dev);
    const torch::Tensor target = b.poses.to(dev);
    std::vector<torch::Tensor> tg;
    for (int k = 0; k < model->n_levels(); ++k) tg.push_back(level_target(c, k, target));
    return ValOutput{w.final_out(), reconstruction_loss(w.cascade.out, tg, c.huber_beta).item<double>()};
  };
  net.step = [model, opt, dev, sk](const data::Batch& b, int64_t epoch) mutable {
    StepOptions so;
    so.epoch = epoch;
    so.skeleton = &sk;
    StepResult r = train_step(model, *opt, batch_inputs(b, dev), so);
    return std::make_pair(r.ret, r.total.item<double>());
  };
  net.save = [model](const std::string& path, const ModelFileInfo& i) mutable { save_model_file(path, model, i); };
  return run_loop(o, ds, cfg, sk, seed, dev, paths, net, t_start);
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
  // The TED Gesture FGD network (EmbeddingNet, pose mode) has its training iteration (train_step_embed) but
  // no loop here yet: asking for it is an error rather than silently training a MotionAE.
  require(cfg.net != FgdNet::kEmbeddingNet, where, "net: embedding_net is not trainable by train-ae yet (issue #13)");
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
