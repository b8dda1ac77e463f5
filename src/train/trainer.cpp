// Training loops (see trainer.h): the published train_epochs schedule for HA2G — validate, keep best and
// periodic checkpoints, train one epoch — plus resume state and JSON-lines metrics; and FGD-network training
// (MotionAE or TED Gesture's EmbeddingNet).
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
#include "baselines/options.h"
#include "modelfile/model_file.h"
#include "model/discriminator.h"
#include "model/motion_ae.h"
#include "model/ha2g_model.h"
#include "skeleton/skeleton.h"
#include "text/embeddings.h"
#include "train/checkpoint.h"
#include "train/distributed.h"
#include "train/losses.h"
#include "train/train_step.h"
#include "train/train_baseline.h"
#include "train/train_embed.h"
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
// random stream alone. Data-parallel: each rank validates its shard (gen_fn makes the draws for the global
// batch and keeps its rows, so they are one process's draws) and the sums are all-reduced.
ValResult validate(torch::nn::Module& net, data::Loader& loader, uint64_t seed, int64_t epoch, torch::Device dev,
                   const FeatureNet* ae, const ValFn& gen_fn, dist::DataParallel* dp) {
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
      real_f.push_back(ae->encode(target).to(torch::kCPU));
      gen_f.push_back(ae->encode(w.out).to(torch::kCPU));
    }
    v.n += bs;
  }
  if (dp) {
    auto s = dp->sum({l1, huber, double(v.n)});
    l1 = s[0];
    huber = s[1];
    v.n = int64_t(s[2]);
    if (ae && !real_f.empty()) {
      // (W, n, d) → (W·n, d): every rank's latents (all ranks ran the same number of batches).
      auto all = [&](std::vector<torch::Tensor>& f) {
        auto g = dp->group().all_gather(torch::cat(f));
        f = {g.reshape({-1, g.size(2)})};
      };
      all(real_f);
      all(gen_f);
    }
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

// Data-parallel: the random draws train_step would make for the whole batch, made for the global batch
// from the generator all ranks share, each rank keeping its rows (so N ranks × b draw what 1 × N·b draws).
void draw_for_global_batch(StepInputs& in, const ModelConfig& cfg, int n_levels, int64_t epoch, dist::DataParallel& dp,
                           torch::Device dev) {
  if (cfg.z_type == ZType::kNone) return;
  const int rank = dp.rank(), world = dp.world_size();
  const int64_t global = in.target.size(0) * world;
  auto& gen = dp.shared_generator();
  auto eps = [&] {
    std::vector<torch::Tensor> v;
    for (int k = 0; k < n_levels; ++k)
      v.push_back(dist::rank_rows(torch::randn({global, cfg.z_size}, gen), rank, world).to(dev));
    return v;
  };
  if (epoch > cfg.loss_warmup && cfg.loss_gan_weight > 0.0) in.eps_dstep = eps();
  in.eps_gstep = eps();
  if ((cfg.z_type == ZType::kSpeaker || cfg.z_type == ZType::kRandom) && cfg.loss_reg_weight > 0.0) {
    if (cfg.z_type == ZType::kSpeaker) {
      auto perm = torch::randperm(global, gen, torch::TensorOptions().dtype(torch::kInt64));
      auto all_vids = dist::interleave_ranks(dp.group().all_gather(in.vid.to(torch::kCPU)));
      in.rand_vids = dist::rank_rows(all_vids.index_select(0, perm), rank, world).to(dev);
    }
    in.eps_rand = eps();
  }
}

std::vector<torch::Tensor> optimizer_params(std::initializer_list<torch::optim::Optimizer*> opts) {
  std::vector<torch::Tensor> v;
  for (auto* o : opts)
    for (auto& g : o->param_groups())
      for (auto& p : g.params()) v.push_back(p);
  return v;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

// What every rank must agree on before training together (train/distributed.h check_same_on_all_ranks).
uint64_t dataset_fingerprint(const data::Dataset& ds) {
  const auto& m = ds.meta();
  std::string s = std::to_string(ds.size("train")) + "/" + std::to_string(ds.size("val")) + "/" +
                  std::to_string(ds.size("test")) + "\n" + join(m.words.words()) + join(m.speakers.words());
  for (double x : m.norm_mean_dir_vec) s += fmt(x, 17) + ",";
  return dist::fingerprint(s);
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
// train one epoch, save the resume state; metrics.jsonl. Data-parallel when `dp` is given: sharded epochs
// and validation, sums over the ranks, rank 0 alone writes (the caller passes `o` quiet for the others).
TrainSummary run_loop(const TrainOptions& o, const std::shared_ptr<const data::Dataset>& ds, const ModelConfig& cfg,
                      const Skeleton& sk, uint64_t seed, torch::Device dev, const RunPaths& paths, LoopNet& net,
                      dist::DataParallel* dp, Clock::time_point t_start) {
  const std::string &last_path = paths.last, &best_path = paths.best, &metrics_path = paths.metrics;
  const int rank = dp ? dp->rank() : 0, world = dp ? dp->world_size() : 1;
  const bool writer = rank == 0;
  std::error_code ec;
  TrainState st;
  st.best_metric_name = o.ae_path.empty() ? "val_loss" : "fgd";
  const int64_t global_batch = cfg.batch_size * world;
  if (o.resume && paths.have_state) {
    std::string used;
    std::vector<std::string> passed_over;
    st = resume_train_state(last_path, *net.module, net.named, &used, &passed_over);
    net.module->train();
    for (const auto& n : passed_over) std::fprintf(stderr, "train: warning: %s; using %s\n", n.c_str(), used.c_str());
    if (dp && !dp->restore_rng_states(st.tensors, dev, seed, st.next_epoch) && !o.quiet)
      std::fprintf(stderr, "train: warning: the state was saved by another number of processes; the per-process "
                           "random streams (dropout) start afresh, the rest continues exactly\n");
    // The position inside the epoch is kept in windows: with another global batch, whole new batches.
    if (st.next_window > 0) st.next_batch = st.next_window / global_batch;
    if (!o.quiet)
      std::fprintf(stderr, "train: resuming %s at epoch %lld%s\n", o.out_dir.c_str(), (long long)st.next_epoch,
                   st.next_batch > 0 ? (", iteration " + std::to_string(st.next_batch)).c_str() : "");
  } else if (o.resume && !o.quiet) {
    std::fprintf(stderr, "train: resuming %s at epoch 0 (it was stopped before its first state was saved)\n", o.out_dir.c_str());
  }
  if (dp) {
    const nlohmann::json opts = {{"seed", seed}, {"epochs", cfg.epochs}, {"limit_train", o.limit_train},
                                 {"limit_val", o.limit_val}, {"save_every", o.save_every},
                                 {"sync_bn", o.dist.sync_bn}, {"resume", o.resume}, {"ae", !o.ae_path.empty()},
                                 {"device", dev.type() == torch::kCUDA ? "cuda" : "cpu"}};
    std::vector<std::pair<std::string, uint64_t>> items = {
        {"config", dist::fingerprint(config_to_json(cfg).dump())},
        {"dataset", dataset_fingerprint(*ds)},
        {"options", dist::fingerprint(opts.dump())}};
    if (o.resume && paths.have_state)
      items.push_back({"resume state", dist::fingerprint(std::to_string(st.next_epoch) + "/" + std::to_string(st.global_step))});
    dist::check_same_on_all_ranks(dp->group(), items);
    // After the check: a rank with another config would have other parameter shapes.
    if (!(o.resume && paths.have_state)) dp->broadcast_module(*net.module);
    if (!o.quiet)
      std::fprintf(stderr, "train: %d processes (%s, %s), batch %lld per process = %lld per iteration%s\n", world,
                   dp->group().backend().c_str(), dp->env().source.c_str(), (long long)cfg.batch_size,
                   (long long)global_batch, o.dist.sync_bn ? ", BatchNorm statistics over all processes" : "");
  }

  FeatureNet ae;
  if (!o.ae_path.empty()) {
    ae = load_feature_net_file(o.ae_path, dev);
    require(ae.pose_dim() == config_pose_dim(cfg), o.ae_path, "autoencoder pose_dim differs from the model's");
  }

  Loaders loaders = make_loaders(ds, cfg, o, seed, rank, world);
  data::Loader &train_loader = *loaders.train, &val_loader = *loaders.val;
  if (writer) start_metrics(o, paths, st.next_epoch, cfg);

  ModelFileInfo info;
  info.words = ds->meta().words.words();
  info.speakers = ds->meta().speakers.words();
  info.mean_dir_vec = sk.mean_dir_vec;
  info.mean_pose = ds->meta().norm_mean_pose;
  info.hint = "trained with ha2g train on " + o.data_dir;
  auto save_model = [&](const std::string& path, int64_t epoch, const ValResult& v) {
    if (!writer) return;
    ModelFileInfo i = info;
    i.training = {{"epoch", epoch}, {"val_loss", num(v.l1)}, {"val_fgd", num(v.fgd)}, {"dataset", o.data_dir},
                  {"seed", seed}, {"config_source", o.config_source}};
    // Only a data-parallel run records its process count: one process's model files stay as they were.
    if (dp) i.training["processes"] = world;
    net.save(path, i);
  };

  TrainSummary sum;
  sum.rank = rank;
  sum.world_size = world;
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
  // Resume state: model, optimizers, position, every RNG (each rank's, gathered: a collective), rank 0 writes.
  auto save_state = [&](TrainState s) {
    s.extra["config"] = config_to_json(cfg);
    s.extra["dataset"] = o.data_dir;
    s.extra["seed"] = seed;
    if (dp) s.extra["processes"] = world;
    s.next_window = s.next_batch * global_batch;
    if (dp) s.tensors = dp->gather_rng_states(dev);
    if (writer) save_train_state(last_path, *net.module, net.named, s);
  };
  auto sum_over_ranks = [&](std::map<std::string, double>& sums, double& total) {
    if (!dp) return;
    std::vector<double> v{total};
    for (const auto& [k, x] : sums) v.push_back(x);
    v = dp->sum(v);
    total = v[0];
    size_t i = 1;
    for (auto& [k, x] : sums) x = v[i++];
  };

  bool first = true;
  const int64_t resume_batch = st.next_batch;
  for (int64_t epoch = st.next_epoch; epoch < cfg.epochs; ++epoch) {
    const auto t_epoch = Clock::now();
    // A state saved mid-epoch: validation and checkpoints of this epoch were done before it was saved.
    const int64_t first_batch = (epoch == sum.first_epoch) ? resume_batch : 0;
    std::map<std::string, double> sums;
    double total = 0;
    int64_t iters = 0;
    ValResult v;
    bool best = false;
    if (first_batch > 0) {
      const auto& p = st.extra.at("epoch_progress");
      v.l1 = p.at("val_loss").is_null() ? NAN : p.at("val_loss").get<double>();
      v.huber = p.at("val_huber").is_null() ? NAN : p.at("val_huber").get<double>();
      v.fgd = p.value("val_fgd", -1.0);
      best = p.value("best", false);
      iters = p.at("iterations").get<int64_t>();
      if (writer) {
        // The epoch's sums so far are over all ranks: rank 0 carries them, the others add theirs.
        total = p.at("total").get<double>();
        for (const auto& [k, x] : p.at("sums").items()) sums[k] = x.get<double>();
      } else {
        for (const auto& [k, x] : p.at("sums").items()) sums[k] = 0;
      }
    } else {
      v = validate(*net.module, val_loader, seed, epoch, dev, ae ? &ae : nullptr, net.validate, dp);
      best = consider_best(v, epoch);
      if (cfg.checkpoint_every > 0 && epoch > 0 && epoch % cfg.checkpoint_every == 0) {
        char name[64];
        std::snprintf(name, sizeof name, "checkpoint_%03lld.safetensors", (long long)epoch);
        save_model((fs::path(o.out_dir) / name).string(), epoch, v);
      }
    }
    if (first) sum.first_val_loss = v.l1;
    first = false;

    net.module->train();
    train_loader.start_epoch(epoch, first_batch);
    Progress bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), train_loader.num_batches(),
                 o.progress);
    if (first_batch > 0) bar.step(first_batch);
    const auto t_train = Clock::now();
    int64_t run_here = 0;
    for (int64_t b_idx = first_batch; auto b = train_loader.next(); ++b_idx) {
      auto [ret, t] = net.step(*b, epoch);
      for (const auto& [k, x] : ret) sums[k] += x;
      total += t;
      ++iters;
      ++run_here;
      ++st.global_step;
      bar.step(1, running_text(sums, iters, total));
      if (o.save_every > 0 && st.global_step % o.save_every == 0 && b_idx + 1 < train_loader.num_batches()) {
        TrainState s = st;
        s.next_epoch = epoch;
        s.next_batch = b_idx + 1;
        auto gs = sums;
        double gt = total;
        sum_over_ranks(gs, gt);
        nlohmann::json js = nlohmann::json::object();
        for (const auto& [k, x] : gs) js[k] = x;
        s.extra["epoch_progress"] = {{"val_loss", num(v.l1)}, {"val_huber", num(v.huber)}, {"val_fgd", v.fgd},
                                     {"best", best},         {"iterations", iters},       {"total", gt},
                                     {"sums", js}};
        save_state(s);
      }
    }
    const double train_seconds = seconds_since(t_train);
    bar.finish(running_text(sums, iters, total));
    sum_over_ranks(sums, total);

    EpochMetrics m;
    m.epoch = epoch;
    const double n_terms = double(std::max<int64_t>(1, iters)) * double(world);
    m.train_loss = iters ? total / n_terms : NAN;
    m.val_loss = v.l1;
    m.val_huber = v.huber;
    m.val_fgd = v.fgd;
    for (const auto& [k, x] : sums) m.terms[k] = x / n_terms;
    m.seconds = seconds_since(t_epoch);
    const double samples_per_s = train_seconds > 0 ? double(run_here * global_batch) / train_seconds : 0;
    nlohmann::json j = {{"epoch", epoch},         {"train_loss", num(m.train_loss)}, {"val_loss", num(m.val_loss)},
                        {"val_huber", num(m.val_huber)}, {"iterations", iters},        {"seconds", m.seconds},
                        {"best", best},           {"d_step", epoch > cfg.loss_warmup && cfg.loss_gan_weight > 0},
                        {"samples_per_s", samples_per_s}, {"processes", world}};
    if (m.val_fgd >= 0) j["val_fgd"] = num(m.val_fgd);
    for (const auto& [k, x] : m.terms) j["train_" + k] = num(x);
    if (writer) append_line(metrics_path, j);
    st.next_epoch = epoch + 1;
    st.next_batch = 0;
    st.extra = nlohmann::json::object();
    save_state(st);
    sum.epochs.push_back(m);
    ++sum.epochs_run;
    sum.last_epoch = epoch;
    log_epoch(o, m);
  }

  // Ours: one more validation after the last epoch, so the final weights are measured (and can be best).
  ValResult v = validate(*net.module, val_loader, seed, cfg.epochs, dev, ae ? &ae : nullptr, net.validate, dp);
  if (first) sum.first_val_loss = v.l1;
  consider_best(v, cfg.epochs);
  sum.final_val_loss = v.l1;
  sum.final_val_fgd = v.fgd;
  nlohmann::json fj = {{"final", true}, {"epoch", cfg.epochs}, {"val_loss", num(v.l1)}, {"val_huber", num(v.huber)},
                       {"best_metric", num(st.best_metric)}, {"best_metric_name", st.best_metric_name},
                       {"best_epoch", st.best_epoch}};
  if (v.fgd >= 0) fj["val_fgd"] = num(v.fgd);
  if (writer) append_line(metrics_path, fj);
  sum.best_metric = st.best_metric;
  sum.best_epoch = st.best_epoch;
  sum.best_metric_name = st.best_metric_name;
  if (fs::exists(best_path, ec)) sum.best_path = best_path;
  if (dp) dp->group().barrier();  // nobody leaves while rank 0 still writes
  sum.seconds = seconds_since(t_start);
  return sum;
}

TrainSummary run_training(const TrainOptions& opts) {
  const auto t_start = Clock::now();
  require_paths(opts);
  require(opts.save_every >= 0, "--save-every", "must be ≥ 0");
  auto ds = data::Dataset::open(opts.data_dir);
  ModelConfig cfg0 = opts.config;
  if (opts.epochs >= 0) cfg0.epochs = opts.epochs;
  const std::string where = opts.config_source.empty() ? "config" : opts.config_source;
  const ModelConfig cfg = finalize_config(cfg0, *ds, where);
  // The baselines' published iterations make their own backward passes and random draws: no gradient
  // all-reduce or global-batch draws are wired into them yet. Refused before any process group is formed.
  require(cfg.model == ModelKind::kHierarchy || !dist::read_env().distributed(), where,
          std::string("model: ") + enum_name(cfg.model) + " cannot be trained data-parallel yet (only hierarchy can)");
  const Skeleton sk = loss_skeleton(cfg, *ds);
  const uint64_t seed = uint64_t(opts.seed >= 0 ? opts.seed : (cfg.random_seed >= 0 ? cfg.random_seed : 0));
  torch::Device dev = parse_device(opts.device);
  // Data-parallel when launched so (torchrun, srun, --nproc-per-node): rank 0 alone writes files and logs.
  std::unique_ptr<dist::DataParallel> dp = dist::DataParallel::from_env(opts.dist, &dev, seed);
  const int rank = dp ? dp->rank() : 0, world = dp ? dp->world_size() : 1;
  TrainOptions o = opts;
  if (rank > 0) {
    o.quiet = true;
    o.progress = false;
  }
  const RunPaths paths = prepare_run_dir(o, /*create=*/rank == 0);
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
    return run_loop(o, ds, cfg, sk, seed, dev, paths, net, dp.get(), t_start);
  }

  HA2GModel model(cfg);
  {
    torch::NoGradGuard ng;
    for (int k = 0; k < model->n_levels(); ++k)
      if (model->generator(k)->text_encoder) model->generator(k)->text_encoder->embedding->weight.copy_(emb);
    model->text->embedding->weight.copy_(emb);
  }
  // Each rank's own stream (dropout) after the common initialisation; rank 0 keeps the single-process one.
  if (rank > 0) torch::manual_seed(seed * 1000003ULL + uint64_t(rank));
  model->to(dev);
  model->train();
  auto opt = std::make_shared<Optimizers>(make_optimizers(model, cfg));
  net.module = model.get();
  net.named = named_optimizers(model, *opt);
  net.validate = [model, dev, world, rank](const data::Batch& b, at::Generator& g) mutable {
    const ModelConfig& c = model->config();
    const WindowOutput w = eval::generate_eval_batch(model, b, g, c.quirks, -1, dev, world, rank);
    const torch::Tensor target = b.poses.to(dev);
    std::vector<torch::Tensor> tg;
    for (int k = 0; k < model->n_levels(); ++k) tg.push_back(level_target(c, k, target));
    return ValOutput{w.final_out(), reconstruction_loss(w.cascade.out, tg, c.huber_beta).item<double>()};
  };
  // Data-parallel: gradients of the optimizers about to step are averaged over the ranks during backward.
  std::shared_ptr<dist::GradReducer> gen_reduce, dis_reduce;
  if (dp) {
    auto gp = optimizer_params({opt->audio.get(), opt->text.get()});
    for (auto& g : opt->gen) {
      auto p = optimizer_params({g.get()});
      gp.insert(gp.end(), p.begin(), p.end());
    }
    gen_reduce = std::make_shared<dist::GradReducer>(dp->group(), gp, /*average=*/true);
    dis_reduce = std::make_shared<dist::GradReducer>(dp->group(), optimizer_params({opt->dis.get()}), true);
  }
  dist::DataParallel* dpp = dp.get();
  net.step = [model, opt, dev, sk, dpp, gen_reduce, dis_reduce](const data::Batch& b, int64_t epoch) mutable {
    StepOptions so;
    so.epoch = epoch;
    so.skeleton = &sk;
    if (dpp) {
      so.before_backward = [&](const char* phase) { (phase[0] == 'd' ? dis_reduce : gen_reduce)->arm(); };
      so.after_backward = [&](const char* phase) { (phase[0] == 'd' ? dis_reduce : gen_reduce)->finish(); };
    }
    StepInputs in = batch_inputs(b, dev);
    if (dpp) draw_for_global_batch(in, model->config(), model->n_levels(), epoch, *dpp, dev);
    StepResult r = train_step(model, *opt, in, so);
    return std::make_pair(r.ret, r.total.item<double>());
  };
  net.save = [model](const std::string& path, const ModelFileInfo& i) mutable { save_model_file(path, model, i); };
  return run_loop(o, ds, cfg, sk, seed, dev, paths, net, dp.get(), t_start);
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
  torch::Device dev = parse_device(o.device);
  auto dp = dist::DataParallel::from_env(o.dist, &dev, uint64_t(o.seed));
  const int rank = dp ? dp->rank() : 0, world = dp ? dp->world_size() : 1;
  const bool writer = rank == 0, quiet = o.quiet || !writer;
  if (writer) ensure_dir(o.out_dir);
  torch::manual_seed(o.seed);
  // The dataset's published FGD network (net: auto): MotionAE for TED-Expressive, EmbeddingNet in pose mode for
  // TED Gesture; `net` chooses either for either skeleton.
  const bool embed = fgd_net_kind(cfg) == FgdNet::kEmbeddingNet;
  FeatureNet ae;
  if (embed)
    ae = EmbeddingNet(fgd_embedding_options(cfg));
  else
    ae = MotionAE(MotionAEOptions(cfg.pose_dim).latent_dim(cfg.latent_dim).linear_leaky_slope(cfg.linear_leaky_slope));
  torch::nn::Module& net = ae.module();
  net.to(dev);
  // Summed over the batch. MotionAE: autoencoder_loss (train_feature_extractor_expressive.py). EmbeddingNet:
  // train_feature_extractor.py's train_iter (per-window mean L1 + the same on frame differences), or with
  // pose_diff_loss false train.py's train_iter_embed (L1 only). Validation as the published evaluate_testset:
  // the same loss for MotionAE, eval_embed's L1 alone for EmbeddingNet.
  auto ae_loss = [&](const torch::Tensor& x, bool training) {
    auto recon = ae.reconstruct(x);
    if (!embed) return autoencoder_loss(recon, x, cfg.cos_weight).loss;
    return embed_recon_loss(recon, x, training && cfg.pose_diff_loss);
  };
  torch::optim::Adam adam(net.parameters(), torch::optim::AdamOptions(cfg.learning_rate)
                                                .betas({cfg.adam_beta1, cfg.adam_beta2})
                                                .eps(1e-8));
  // Data-parallel: the loss is a sum over the batch, so the ranks' gradients are summed (= one process
  // with batch N·b).
  std::unique_ptr<dist::GradReducer> reduce;
  if (dp) {
    const nlohmann::json opts = {{"seed", o.seed},           {"config", config_json(cfg)}, {"limit_train", o.limit_train},
                                 {"limit_val", o.limit_val}, {"sync_bn", o.dist.sync_bn}};
    dist::check_same_on_all_ranks(dp->group(), {{"options", dist::fingerprint(opts.dump())},
                                                {"dataset", dataset_fingerprint(*ds)}});
    dp->broadcast_module(net);  // after the check: another config would have other shapes
    reduce = std::make_unique<dist::GradReducer>(dp->group(), net.parameters(), /*average=*/false);
  }

  data::LoaderOptions lo;
  lo.split = "train";
  lo.batch_size = cfg.batch_size;
  lo.seed = uint64_t(o.seed);
  lo.workers = o.workers;
  lo.limit = o.limit_train;
  lo.rank = rank;
  lo.world_size = world;
  data::Loader train_loader(ds, lo);
  require(train_loader.num_batches() > 0, o.data_dir, "the training split has fewer windows than one batch");
  data::LoaderOptions vo = lo;
  vo.split = ds->size("val") >= 2 ? "val" : "train";
  vo.shuffle = false;
  vo.limit = o.limit_val;
  int64_t n_val = vo.limit > 0 ? std::min(vo.limit, ds->size(vo.split)) : ds->size(vo.split);
  vo.batch_size = std::max<int64_t>(world > 1 ? 1 : 2, std::min<int64_t>(cfg.batch_size, n_val / world));
  data::Loader val_loader(ds, vo);

  const std::string best_path = (fs::path(o.out_dir) / "fgd_net.safetensors").string();
  const std::string last_path = (fs::path(o.out_dir) / "fgd_net_last.safetensors").string();
  const std::string metrics_path = (fs::path(o.out_dir) / "metrics_ae.jsonl").string();
  if (writer) write_bytes_atomic(metrics_path, "");

  auto val_loss = [&]() {
    net.eval();
    torch::NoGradGuard ng;
    double s = 0;
    int64_t n = 0;
    val_loader.start_epoch(0);
    while (auto b = val_loader.next()) {
      s += ae_loss(b->poses.to(dev), false).item<double>();  // summed over the batch
      n += b->size();
    }
    net.train();
    if (dp) {
      auto t = dp->sum({s, double(n)});
      s = t[0];
      n = int64_t(t[1]);
    }
    return n ? s / double(n) : NAN;
  };

  AeTrainSummary sum;
  sum.best_val_loss = INFINITY;
  sum.first_val_loss = val_loss();
  nlohmann::json base_info = {{"dataset", o.data_dir}, {"seed", o.seed}, {"trained_by", "ha2g train-ae"}, {"config", config_json(cfg)},
                               {"net", enum_name(fgd_net_kind(cfg))}};
  for (int64_t epoch = 0; epoch < cfg.epochs; ++epoch) {
    const auto t_epoch = Clock::now();
    // StepLR(step_size, gamma) stepped once per epoch.
    const double lr = cfg.learning_rate * std::pow(cfg.lr_gamma, double(epoch / cfg.lr_step_epochs));
    static_cast<torch::optim::AdamOptions&>(adam.param_groups()[0].options()).lr(lr);
    net.train();
    train_loader.start_epoch(epoch);
    Progress bar("ae epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), train_loader.num_batches(),
                 o.progress && writer);
    double s = 0;
    int64_t n = 0;
    while (auto b = train_loader.next()) {
      adam.zero_grad();
      auto loss = ae_loss(b->poses.to(dev), true);
      require(torch::isfinite(loss).item<bool>(), "train-ae", "loss is not finite (diverged or bad data)");
      if (reduce) reduce->arm();
      loss.backward();
      if (reduce) reduce->finish();
      adam.step();
      s += loss.item<double>();
      n += b->size();
      bar.step(1, "loss " + fmt(s / double(n)));
    }
    bar.finish("loss " + fmt(n ? s / double(n) : NAN));
    if (dp) {
      auto t = dp->sum({s, double(n)});
      s = t[0];
      n = int64_t(t[1]);
    }
    double v = val_loss();
    bool best = std::isfinite(v) && v < sum.best_val_loss;
    nlohmann::json info = base_info;
    info["epoch"] = epoch + 1;
    info["val_loss"] = num(v);
    if (best) {
      sum.best_val_loss = v;
      sum.best_epoch = epoch;
      if (writer) save_fgd_net_file(best_path, ae, info);
      sum.best_path = best_path;
    }
    if (writer) save_fgd_net_file(last_path, ae, info);
    if (writer) append_line(metrics_path, {{"epoch", epoch}, {"train_loss", num(n ? s / double(n) : NAN)}, {"val_loss", num(v)},
                               {"lr", lr}, {"best", best}, {"seconds", seconds_since(t_epoch)}});
    sum.final_val_loss = v;
    ++sum.epochs_run;
    if (!quiet)
      std::fprintf(stderr, "ae epoch %lld: train loss %s, val loss %s\n", (long long)epoch, fmt(n ? s / double(n) : NAN).c_str(),
                   fmt(v).c_str());
  }
  if (sum.epochs_run == 0) sum.final_val_loss = sum.first_val_loss;
  sum.last_path = last_path;
  sum.rank = rank;
  sum.world_size = world;
  if (dp) dp->group().barrier();
  sum.seconds = seconds_since(t_start);
  return sum;
}

}  // namespace ha2g::train
