// The evaluation protocol over a dataset split and BC of a single motion (see evaluator.h).
#include "eval/evaluator.h"

#include <ATen/CPUGeneratorImpl.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/error.h"
#include "common/progress.h"
#include "common/seeds.h"
#include "data/loader.h"
#include "data/store.h"
#include "text/vocab.h"

namespace ha2g::eval {
namespace {

nlohmann::json num_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json acc_json(const BeatAccumulator& a) {
  return {{"value", a.defined() ? nlohmann::json(a.value()) : nlohmann::json(nullptr)},
          {"defined", a.defined()},
          {"windows_used", a.samples},
          {"onsets", a.onsets},
          {"motion_beats", a.motion_beats},
          {"skipped_no_motion_beat", a.skipped_no_motion_beat},
          {"skipped_no_onset", a.skipped_no_onset}};
}

nlohmann::json sweep_json(const std::vector<SweepPoint>& pts) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& p : pts)
    a.push_back({{"threshold", p.threshold},
                 {"bc_with_mean", p.with_mean.defined() ? nlohmann::json(p.with_mean.value()) : nlohmann::json(nullptr)},
                 {"bc_without_mean",
                  p.without_mean.defined() ? nlohmann::json(p.without_mean.value()) : nlohmann::json(nullptr)},
                 {"windows_with_mean", p.with_mean.samples},
                 {"windows_without_mean", p.without_mean.samples}});
  return a;
}

std::string fmt(double v, int prec = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string bc_cell(const BeatAccumulator& a) {
  if (!a.defined()) return "n/a (no window with a motion beat and an onset)";
  return fmt(a.value()) + "  (" + std::to_string(a.samples) + " windows, " + std::to_string(a.onsets) + " onsets)";
}

std::vector<double> window_onsets(const torch::Tensor& audio_row, const OnsetOptions& o) {
  auto a = audio_row.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return onset_times(a.data_ptr<float>(), a.numel(), o);
}

}  // namespace

nlohmann::json EvalReport::to_json() const {
  nlohmann::json j;
  j["format"] = "ha2g-evaluation";
  j["version"] = 1;
  j["split"] = split;
  j["windows"] = windows;
  j["batches"] = batches;
  j["batch_size"] = batch_size;
  j["fgd"] = num_or_null(fgd.value);
  j["fgd_detail"] = {{"mean_term", num_or_null(fgd.mean_term)}, {"trace_term", num_or_null(fgd.trace_term)},
                     {"tr_sqrt", num_or_null(fgd.tr_sqrt)},     {"max_imag", num_or_null(fgd.max_imag)},
                     {"retried", fgd.retried},                  {"failed", fgd.failed},
                     {"note", fgd.note}};
  j["feat_dist"] = num_or_null(feat_dist);
  j["l1"] = num_or_null(l1);
  const BeatAccumulator& h = bc_headline_with_mean ? bc_with_mean : bc_without_mean;
  j["bc"] = h.defined() ? nlohmann::json(h.value()) : nlohmann::json(nullptr);
  j["bc_variant"] = bc_headline_with_mean ? "with_mean" : "without_mean";
  j["bc_with_mean"] = acc_json(bc_with_mean);
  j["bc_without_mean"] = acc_json(bc_without_mean);
  j["diversity"] = num_or_null(diversity());
  j["diversity_pairing"] = diversity_headline_batch ? "batch" : "random";
  j["diversity_batch_pairs"] = num_or_null(diversity_batch);
  j["diversity_random_pairs"] = {{"mean", num_or_null(diversity_random.mean)},
                                 {"std", num_or_null(diversity_random.std)},
                                 {"per_group", diversity_random.per_group},
                                 {"pairs", diversity_random.pairs},
                                 {"groups", int64_t(diversity_random.per_group.size())}};
  if (!sweep.empty()) j["bc_sweep"] = sweep_json(sweep);
  j["seconds"] = seconds;
  j["settings"] = settings;
  return j;
}

std::string EvalReport::table() const {
  std::ostringstream s;
  auto row = [&](const std::string& k, const std::string& v) {
    char b[64];
    std::snprintf(b, sizeof b, "  %-34s ", k.c_str());
    s << b << v << "\n";
  };
  s << "evaluation on split '" << split << "': " << windows << " windows (" << batches << " batches of " << batch_size
    << ") in " << fmt(seconds, 1) << " s (" << fmt(seconds > 0 ? double(windows) / seconds : 0.0, 1) << " windows/s)\n";
  row("FGD", fgd.failed ? fmt(fgd.value, 0) + "  (" + fgd.note + ")" : fmt(fgd.value) + (fgd.retried ? "  (retried with 1e-6·I)" : ""));
  row(std::string("BC (") + (bc_headline_with_mean ? "angles + mean dir vec" : "angles without mean") + ")",
      bc_cell(bc_headline_with_mean ? bc_with_mean : bc_without_mean));
  row(std::string("BC (") + (bc_headline_with_mean ? "angles without mean" : "angles + mean dir vec") + ")",
      bc_cell(bc_headline_with_mean ? bc_without_mean : bc_with_mean));
  const std::string dr = fmt(diversity_random.mean, 3) + " ± " + fmt(diversity_random.std, 3) + "  (" +
                         std::to_string(diversity_random.pairs) + " random pairs × " +
                         std::to_string(diversity_random.per_group.size()) + " seeds)";
  const std::string db = fmt(diversity_batch, 3) + "  (published batch pairing)";
  row("Diversity", diversity_headline_batch ? db : dr);
  row("Diversity (other pairing)", diversity_headline_batch ? dr : db);
  row("feature distance (real vs generated)", fmt(feat_dist, 3));
  row("L1 reconstruction loss", fmt(l1, 5));
  if (!sweep.empty()) {
    s << "  BC threshold sweep:\n    threshold  with mean   without mean\n";
    for (const auto& p : sweep)
      s << "    " << fmt(p.threshold, 2) << "       "
        << (p.with_mean.defined() ? fmt(p.with_mean.value()) : std::string("  n/a ")) << "      "
        << (p.without_mean.defined() ? fmt(p.without_mean.value()) : std::string("  n/a ")) << "\n";
  }
  return s.str();
}

void require_same_architecture(const ModelConfig& model_cfg, const ModelConfig& eval_cfg, const std::string& where) {
  const auto a = config_to_json(model_cfg), b = config_to_json(eval_cfg);
  static const char* keys[] = {"dataset",      "pose_dim",    "holistic",      "n_levels",          "audio_levels",
                               "identity",     "z_type",      "input_context", "hidden_size",       "n_layers",
                               "n_pre_poses",  "z_size",      "feat_size",     "speaker_embed_size", "n_mels",
                               "wordembed_dim", "n_words",    "n_speakers"};
  for (const char* k : keys) {
    if (!a.contains(k) || !b.contains(k)) continue;
    // 0 = "from the dataset" in a config: nothing to compare.
    if ((std::string(k) == "n_words" || std::string(k) == "n_speakers" || std::string(k) == "n_levels") &&
        b[k].is_number_integer() && b[k].get<int64_t>() == 0)
      continue;
    if (std::string(k) == "n_levels" && a[k].is_number_integer() && a[k].get<int64_t>() == 0) continue;
    require(a[k] == b[k], where,
            std::string(k) + " is " + b[k].dump() + " in this config but " + a[k].dump() +
                " in the model (the config describes a different model)");
  }
  if (b.contains("identity") && b["identity"] == "frames")
    require(a["n_ref_frames"] == b["n_ref_frames"], where, "n_ref_frames differs from the model's");
}

namespace {
// The protocol's speakers: `speaker` for every window when ≥ 0, else uniform over 1..n_spk−1 from `gen`
// (drawn for the global batch of `shards` processes, this one keeping its rows).
torch::Tensor eval_speakers(const ModelConfig& cfg, int64_t B, int64_t speaker, torch::Generator& gen,
                            int64_t shards = 1, int64_t shard = 0) {
  return speaker >= 0 ? torch::full({B}, speaker, torch::TensorOptions().dtype(torch::kInt64))
                      : shard_rows(draw_eval_speakers(cfg, B * shards, gen), shards, shard);
}
}  // namespace

WindowOutput generate_eval_batch(HA2GModel& model, const data::Batch& b, torch::Generator& gen,
                                 const ModelQuirks& quirks, int64_t speaker, torch::Device device, int64_t shards,
                                 int64_t shard) {
  const ModelConfig& cfg = model->config();
  const int64_t B = b.size();
  WindowInputs in;
  in.spec = b.mel.to(device);
  in.text = b.words.to(device);
  in.seed = b.poses.to(device);
  in.vid = eval_speakers(cfg, B, speaker, gen, shards, shard).to(device);
  WindowPolicy policy;
  policy.generator = &gen;
  policy.quirks = &quirks;
  policy.draw_stride = shards;
  policy.draw_offset = shard;
  return forward_window(model, in, policy);
}

BaselineInputs baseline_inputs(const data::Batch& b, torch::Device device) {
  BaselineInputs in;
  in.spec = b.mel.to(device);
  in.audio = b.audio.to(device);
  in.words = b.words.to(device);
  in.vid = b.speaker.to(device);
  in.poses = b.poses.to(device);
  return in;
}

torch::Tensor generate_baseline_eval_batch(BaselineModel& model, const data::Batch& b, torch::Generator& gen,
                                           int64_t speaker, torch::Device device) {
  const ModelConfig& cfg = model->config();
  const int64_t B = b.size();
  BaselineInputs in = baseline_inputs(b, device);
  if (cfg.model == ModelKind::kMultimodalContext && cfg.z_type == ZType::kSpeaker)
    in.vid = eval_speakers(cfg, B, speaker, gen).to(device);
  torch::Tensor eps = draw_baseline_eps(cfg, B, gen);
  return model->generate(in, eps.defined() ? eps.to(device) : eps);
}

EvalReport evaluate(HA2GModel& model, const FeatureNet& ae, std::shared_ptr<const data::Dataset> ds,
                    const std::vector<std::string>& model_words, const EvalOptions& opt) {
  require(bool(model), "evaluate", "missing model");
  model->eval();
  return evaluate(
      model->config(),
      [&](const data::Batch& b, torch::Generator& g) {
        return generate_eval_batch(model, b, g, opt.quirks, opt.speaker, opt.device).final_out();
      },
      ae, std::move(ds), model_words, opt);
}

EvalReport evaluate(BaselineModel& model, const FeatureNet& ae, std::shared_ptr<const data::Dataset> ds,
                    const std::vector<std::string>& model_words, const EvalOptions& opt) {
  require(bool(model), "evaluate", "missing model");
  model->eval();
  return evaluate(
      model->config(),
      [&](const data::Batch& b, torch::Generator& g) { return generate_baseline_eval_batch(model, b, g, opt.speaker, opt.device); },
      ae, std::move(ds), model_words, opt);
}

std::shared_ptr<const Vocab> model_word_vocab(const ModelConfig& cfg, const data::Dataset& ds,
                                              const std::vector<std::string>& model_words) {
  // Word slots must index the model's embedding: re-index with the model's vocabulary when it differs.
  const auto& ds_words = ds.meta().words.words();
  if (!model_words.empty() && model_words != ds_words)
    return std::make_shared<const Vocab>(Vocab::from_json({{"kind", "words"}, {"words", model_words}}, "model vocabulary"));
  require(int64_t(ds_words.size()) <= cfg.n_words, ds.dir(),
          "dataset vocabulary (" + std::to_string(ds_words.size()) + " words) is larger than the model's (" +
              std::to_string(cfg.n_words) + ") and the model file has no vocabulary to re-index with");
  return nullptr;
}

EvalReport evaluate(const ModelConfig& cfg, const BatchGenerator& generate, const FeatureNet& ae,
                    std::shared_ptr<const data::Dataset> ds, const std::vector<std::string>& model_words,
                    const EvalOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  require(bool(ae) && bool(ds), "evaluate", "missing autoencoder or dataset");
  const Skeleton& sk = config_skeleton(cfg);
  require(ds->skeleton().name == sk.name, ds->dir(),
          "dataset skeleton '" + ds->skeleton().name + "' does not match the model's '" + sk.name + "'");
  require(ae.pose_dim() == config_pose_dim(cfg), "autoencoder",
          "FGD network is for pose dim " + std::to_string(ae.pose_dim()) + " but the model generates " +
              std::to_string(cfg.pose_dim) + " (" + sk.name + "); use the autoencoder trained on this dataset");
  require(cfg.n_poses == 34, "evaluate", "the FGD network needs 34-frame windows, the model has n_poses " +
                                             std::to_string(cfg.n_poses));

  const int split = data::split_index(opt.split);
  int64_t n = ds->size(split);
  if (opt.limit > 0) n = std::min(n, opt.limit);
  const int64_t bs = opt.batch_size > 0 ? opt.batch_size : cfg.eval_batch_size;
  require(bs >= 1, "evaluate", "batch size must be ≥ 1");
  require(n >= 2, ds->dir(),
          "split '" + opt.split + "' has " + std::to_string(n) + " windows; FGD and Diversity need at least 2");
  const int64_t used = opt.drop_last ? (n / bs) * bs : n;
  require(used >= 2, ds->dir(),
          "split '" + opt.split + "' has " + std::to_string(n) + " windows: no full batch of " + std::to_string(bs) +
              " (the published protocol drops the last partial batch; use a smaller --batch-size or --keep-last)");

  const std::shared_ptr<const Vocab> vocab = model_word_vocab(cfg, *ds, model_words);
  if (opt.speaker >= 0)
    require(opt.speaker < cfg.n_speakers, "--speaker",
            "speaker id " + std::to_string(opt.speaker) + " out of range 0.." + std::to_string(cfg.n_speakers - 1));

  data::LoaderOptions lo;
  lo.split = opt.split;
  lo.batch_size = bs;
  lo.shuffle = false;
  lo.seed = opt.seed;
  lo.drop_last = opt.drop_last;
  lo.workers = opt.workers;
  lo.vocab = vocab;
  lo.limit = opt.limit;
  data::Loader loader(ds, lo);

  ae.module().eval();
  torch::NoGradGuard ng;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(opt.seed, SeedStream::kEvaluation));

  EvalReport rep;
  rep.split = opt.split;
  rep.batch_size = bs;
  rep.bc_headline_with_mean = opt.quirks.bc_add_mean;
  rep.diversity_headline_batch = opt.quirks.diversity_batch_pairs;
  BeatOptions bo;
  bo.threshold = opt.bc_threshold;
  bo.sigma = opt.bc_sigma;
  bo.fps = double(cfg.motion_resampling_framerate);
  std::unique_ptr<BeatSweep> sweep;
  if (opt.bc_sweep) sweep = std::make_unique<BeatSweep>(sweep_thresholds(), opt.bc_sigma, bo.fps);

  std::vector<torch::Tensor> real_f, gen_f;
  double l1_sum = 0;
  Progress prog("evaluate", loader.num_batches(), opt.progress);
  loader.start_epoch(0);
  while (auto b = loader.next()) {
    const int64_t B = b->size();
    auto target = b->poses.to(opt.device);
    const auto out = generate(*b, gen);
    l1_sum += torch::l1_loss(out, target).item<double>() * double(B);
    real_f.push_back(ae.encode(target).to(torch::kCPU, torch::kFloat32));
    gen_f.push_back(ae.encode(out).to(torch::kCPU, torch::kFloat32));

    std::vector<std::vector<double>> onsets;
    for (int64_t i = 0; i < B; ++i) onsets.push_back(window_onsets(b->audio[i], opt.onsets));
    const auto out_cpu = out.to(torch::kCPU);
    bo.add_mean_dir_vec = true;
    accumulate_bc(out_cpu, onsets, sk, bo, rep.bc_with_mean);
    bo.add_mean_dir_vec = false;
    accumulate_bc(out_cpu, onsets, sk, bo, rep.bc_without_mean);
    if (sweep) sweep->add(out_cpu, onsets, sk);
    rep.windows += B;
    ++rep.batches;
    prog.step(1, "FGD windows " + std::to_string(rep.windows));
  }
  prog.finish();
  require(rep.windows >= 2, ds->dir(), "fewer than 2 windows were generated");

  auto real = torch::cat(real_f), genr = torch::cat(gen_f);
  rep.fgd = frechet_distance(genr, real, opt.frechet);
  rep.feat_dist = feature_distance(real, genr);
  rep.l1 = l1_sum / double(rep.windows);
  // The published pairing stacks whole batches: only batches of the full size can be paired row by row.
  std::vector<torch::Tensor> full;
  for (const auto& f : gen_f)
    if (f.size(0) == bs) full.push_back(f);
  rep.diversity_batch = full.empty() ? 0.0 : diversity_batch_pairs(full, opt.seed);
  rep.diversity_random = diversity_random_pairs(genr, opt.diversity_pairs, opt.diversity_groups, opt.seed);
  if (sweep) rep.sweep = sweep->points();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  rep.settings = {{"seed", opt.seed},
                  {"speaker", opt.speaker >= 0 ? nlohmann::json(opt.speaker) : nlohmann::json("random 1..n_spk-1")},
                  {"bc_threshold", opt.bc_threshold},
                  {"bc_sigma", opt.bc_sigma},
                  {"drop_last", opt.drop_last},
                  {"limit", opt.limit},
                  {"eps_in_eval", opt.quirks.eps_in_eval},
                  {"face_column_shift", opt.quirks.face_column_shift},
                  {"diversity_pairs", opt.diversity_pairs},
                  {"diversity_groups", opt.diversity_groups},
                  {"reindexed_words", bool(vocab)},
                  {"fgd_net", enum_name(ae.kind())},
                  {"dataset", ds->dir()}};
  return rep;
}

nlohmann::json MotionBCReport::to_json() const {
  nlohmann::json j = {{"format", "ha2g-motion-bc"},
                      {"frames", frames},
                      {"source_fps", source_fps},
                      {"duration_s", duration_s},
                      {"audio_duration_s", audio_duration_s},
                      {"audio_onsets", onsets},
                      {"audio_onsets_after_motion_end", onsets_outside},
                      {"motion_beats_with_mean", beats_with_mean},
                      {"motion_beats_without_mean", beats_without_mean},
                      {"bc_with_mean", with_mean.defined() ? nlohmann::json(with_mean.value()) : nlohmann::json(nullptr)},
                      {"bc_without_mean",
                       without_mean.defined() ? nlohmann::json(without_mean.value()) : nlohmann::json(nullptr)}};
  if (!sweep.empty()) j["bc_sweep"] = sweep_json(sweep);
  return j;
}

torch::Tensor normalized_at_bc_rate(const torch::Tensor& unit_dirs, const torch::Tensor& keypoints, double fps,
                                    const Skeleton& sk) {
  constexpr double kBcFps = 15.0;  // the rate the published angle statistics were computed at
  require(fps > 0 && fps <= 1000, "--fps", "frame rate must be in (0, 1000]");
  torch::Tensor unit = unit_dirs;
  if (std::abs(fps - kBcFps) >= 1e-9) {
    require(keypoints.defined() && keypoints.dim() == 3 && keypoints.size(0) >= 2, "motion",
            "need at least 2 frames of keypoints to resample to 15 fps");
    unit = keypoints_to_dir_vec(resample_pose_seq(keypoints, double(keypoints.size(0)) / fps, kBcFps), sk);
  }
  require(unit.defined() && unit.size(0) > 0, "motion", "no frames");
  return normalize_dir_vec(unit.reshape({unit.size(0), -1}).to(torch::kFloat32), sk);
}

MotionBCReport motion_bc(const torch::Tensor& normalized, const Skeleton& sk, const std::vector<float>& audio16k,
                         const MotionBCOptions& opt) {
  require(normalized.defined() && normalized.dim() == 2 && normalized.size(1) == sk.pose_dim(), "motion",
          "expected (T, " + std::to_string(sk.pose_dim()) + ") direction vectors");
  require(normalized.size(0) >= 4, "motion", "motion has " + std::to_string(normalized.size(0)) +
                                                 " frames; beats need at least 4");
  require(!audio16k.empty(), "audio", "no audio samples");
  MotionBCReport r;
  r.frames = normalized.size(0);
  r.duration_s = double(r.frames) / 15.0;
  r.audio_duration_s = double(audio16k.size()) / MelOptions{}.sample_rate;
  std::vector<double> onsets;
  for (double t : onset_times(audio16k.data(), int64_t(audio16k.size()), opt.onsets)) {
    if (t < r.duration_s) onsets.push_back(t);
    else ++r.onsets_outside;
  }
  r.onsets = int64_t(onsets.size());
  auto x = normalized.unsqueeze(0);
  BeatOptions bo;
  bo.threshold = opt.threshold;
  bo.sigma = opt.sigma;
  for (int variant = 0; variant < 2; ++variant) {
    bo.add_mean_dir_vec = variant == 0;
    auto rate = angle_change_rate(x, sk, bo.add_mean_dir_vec)[0];
    const auto nb = int64_t(motion_beat_frames(rate, opt.threshold).size());
    (variant == 0 ? r.beats_with_mean : r.beats_without_mean) = nb;
    accumulate_bc(x, {onsets}, sk, bo, variant == 0 ? r.with_mean : r.without_mean);
  }
  if (opt.sweep) {
    BeatSweep sw(sweep_thresholds(), opt.sigma, 15.0);
    sw.add(x, {onsets}, sk);
    r.sweep = sw.points();
  }
  return r;
}

}  // namespace ha2g::eval
