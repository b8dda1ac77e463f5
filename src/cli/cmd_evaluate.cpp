// `ha2g evaluate` (FGD, BC, Diversity, L1 of a model on a dataset split) and `ha2g evaluate-motion`
// (Beat Consistency of any motion against its audio).
#include <cstdio>
#include <filesystem>
#include <memory>

#include "audio/audio.h"
#include "cli/any_model.h"
#include "cli/command.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/runtime.h"
#include "data/store.h"
#include "eval/evaluator.h"
#include "media/audio_input.h"
#include "modelfile/model_file.h"
#include "render/motion.h"
#include "render/plot.h"

namespace ha2g::cli {
namespace {
namespace fs = std::filesystem;

std::string join(const std::string& dir, const std::string& name) { return (fs::path(dir) / name).string(); }

void write_sweep_files(const std::string& out_dir, const std::vector<eval::SweepPoint>& sweep, const std::string& title) {
  ensure_dir(out_dir);
  const std::string csv = join(out_dir, "bc_sweep.csv"), png = join(out_dir, "bc_sweep.png");
  eval::write_sweep_csv(csv, sweep);
  write_line_plot_png(png, eval::sweep_plot(sweep, title));
  std::printf("wrote %s\nwrote %s\n", csv.c_str(), png.c_str());
}

struct EvalArgs {
  std::string model, data, ae, split = "val", out = ".", config, device = "cpu";
  std::vector<std::string> quirks;
  uint64_t seed = 0;
  int64_t speaker = -1, batch_size = 0, limit = 0;
  double threshold = 0.03;
  bool sweep = false, keep_last = false, quiet = false;
  int workers = 2, threads = 0;
};

int run_evaluate(const EvalArgs& a) {
  use_all_cores(a.threads);
  reuse_freed_memory();
  const torch::Device dev = parse_device(a.device);
  // HA2G or one of the baselines (docs/baselines.md): the same protocol, each network's evaluation call.
  AnyModel m = load_any_model(a.model, dev);
  const ModelConfig& mcfg = m.config();
  // Evaluation switches: the model's quirks (what it was trained with); an ablation/eval config may set the
  // evaluation-only ones and the batch size, but must describe the same network; --quirk overrides all.
  ModelConfig ecfg = mcfg;
  if (!a.config.empty()) {
    ModelConfig c = load_model_config(a.config);
    eval::require_same_architecture(mcfg, c, a.config);
    ecfg.quirks.bc_add_mean = c.quirks.bc_add_mean;
    ecfg.quirks.diversity_batch_pairs = c.quirks.diversity_batch_pairs;
    ecfg.quirks.eps_in_eval = c.quirks.eps_in_eval;
    ecfg.eval_batch_size = c.eval_batch_size;
  }
  for (const auto& q : a.quirks) apply_config_override(ecfg, "quirks." + q, "--quirk");

  FeatureNet ae = load_feature_net_file(a.ae, dev);
  auto ds = data::Dataset::open(a.data);

  eval::EvalOptions o;
  o.split = a.split;
  o.batch_size = a.batch_size > 0 ? a.batch_size : ecfg.eval_batch_size;
  o.drop_last = !a.keep_last;
  o.limit = a.limit;
  o.seed = a.seed;
  o.speaker = a.speaker;
  o.quirks = ecfg.quirks;
  o.bc_threshold = a.threshold;
  o.bc_sweep = a.sweep;
  o.workers = a.workers;
  o.progress = !a.quiet;
  o.device = dev;
  eval::EvalReport rep = m.evaluate(ae, ds, o);
  rep.settings["model_kind"] = enum_name(mcfg.model);
  rep.settings["model"] = a.model;
  rep.settings["autoencoder"] = a.ae;
  if (!a.config.empty()) rep.settings["config"] = a.config;
  rep.settings["model_config_name"] = mcfg.name;

  std::printf("%s", rep.table().c_str());
  ensure_dir(a.out);
  const std::string json_path = join(a.out, "evaluation.json");
  write_file_atomic(json_path, [&](std::ostream& os) { os << rep.to_json().dump(2) << "\n"; });
  std::printf("wrote %s\n", json_path.c_str());
  if (a.sweep) write_sweep_files(a.out, rep.sweep, "BC vs. threshold — " + mcfg.name + " (" + a.split + ")");
  return 0;
}

Command evaluate_cmd(
    "evaluate",
    {"--model M --data DIR --ae AE [--split val|test] [--bc-sweep] [--out DIR]",
     "FGD, BC (both angle variants), Diversity and L1 of a model on a dataset split, with the published protocol",
     "ha2g evaluate --model run1/best.safetensors --data synth --ae fgd_net.safetensors --split val"},
    "Evaluate a model on a dataset split with the published protocol (DESIGN §14): every window is generated\n"
    "from its ground-truth seed poses, a random speaker (1..n_spk-1) and eps ~ N(0, I); reports FGD (motion-\n"
    "autoencoder latents), Beat Consistency (both angle variants), Diversity (500 random pairs x 10 seeds and\n"
    "the published batch pairing) and the L1 reconstruction loss; writes <out>/evaluation.json.\n"
    "Ablation configs (configs/ablation_*.yml) are accepted with --config; they must match the model.",
    [](CLI::App& app) {
      auto a = std::make_shared<EvalArgs>();
      app.add_option("--model", a->model, "model file (.safetensors) to evaluate")->required();
      app.add_option("--data", a->data, "built dataset folder (ha2g dataset build)")->required();
      app.add_option("--ae", a->ae, "FGD feature network file (ha2g train-ae or ha2g import): MotionAE (TED-Expressive) or EmbeddingNet (TED Gesture), kind read from the file")->required();
      app.add_option("--split", a->split, "val | test | train")->default_val("val")
          ->check(CLI::IsMember({"val", "test", "train"}));
      app.add_option("--seed", a->seed, "random seed: speakers, eps and the diversity draws")->default_val(0);
      app.add_option("--out", a->out, "output folder for evaluation.json (and bc_sweep.csv/.png)")->default_val(".");
      app.add_option("--config", a->config, "evaluation/ablation config (YAML); must describe the model's network");
      app.add_option("--quirk", a->quirks,
                     "override a switch, e.g. --quirk bc_add_mean=false, --quirk diversity_batch_pairs=false "
                     "(repeatable)");
      app.add_option("--speaker", a->speaker, "give every window this speaker id (default: random per window)");
      app.add_option("--batch-size", a->batch_size, "evaluation batch size (default: the config's, published 32)");
      app.add_flag("--keep-last", a->keep_last, "also evaluate the last partial batch (published: dropped)");
      app.add_option("--limit", a->limit, "evaluate only the first N windows (0 = all)")->default_val(0);
      app.add_flag("--bc-sweep", a->sweep, "BC at thresholds 0.01..0.30 (step 0.01): bc_sweep.csv and bc_sweep.png");
      app.add_option("--bc-threshold", a->threshold, "motion-beat threshold of the reported BC")->default_val(0.03);
      app.add_option("--device", a->device, "cpu | cuda | cuda:N")->default_val("cpu");
      app.add_option("--workers", a->workers, "data loader threads")->default_val(2);
      app.add_option("--threads", a->threads, "CPU threads (0 = all cores)")->default_val(0);
      app.add_flag("-q,--quiet", a->quiet, "no progress bar");
      return [a]() { return run_evaluate(*a); };
    });

struct MotionArgs {
  std::string motion, audio, out = ".", resampler = "resampy";
  double fps = 15.0, threshold = 0.03;
  bool sweep = false, json = false;
  CLI::Option* fps_opt = nullptr;
};

int run_evaluate_motion(const MotionArgs& a) {
  use_all_cores();
  Motion m = load_motion(a.motion);
  require(m.skeleton != nullptr && m.n_frames() > 0, a.motion, "no frames");
  const Skeleton& sk = *m.skeleton;
  const double fps = (a.fps_opt && a.fps_opt->count() > 0) ? a.fps : m.fps;
  // BC's statistics are per 15-fps frame: the model's own 15-fps vectors pass through unchanged.
  const torch::Tensor normalized = std::abs(fps - 15.0) < 1e-9 && m.normalized.defined()
                                       ? m.normalized
                                       : eval::normalized_at_bc_rate(unit_directions(m), m.keypoints, fps, sk);
  media::AudioInput input;  // any audio or video file
  input.path = a.audio;
  input.read.resampler = parse_resampler(a.resampler, "--resampler");
  std::vector<float> audio = media::load_audio_input(input);
  eval::MotionBCOptions o;
  o.threshold = a.threshold;
  o.sweep = a.sweep;
  eval::MotionBCReport r = eval::motion_bc(normalized, sk, audio, o);
  r.source_fps = fps;

  std::printf("motion %s: %lld frames at %g fps -> %lld frames at 15 fps (%.2f s)\n", a.motion.c_str(),
              (long long)m.n_frames(), fps, (long long)r.frames, r.duration_s);
  std::printf("audio  %s: %.2f s, %lld onsets within the motion", a.audio.c_str(), r.audio_duration_s,
              (long long)r.onsets);
  if (r.onsets_outside > 0) std::printf(" (%lld after its end, not scored)", (long long)r.onsets_outside);
  std::printf("\n");
  auto line = [](const char* name, const eval::BeatAccumulator& acc, int64_t beats) {
    if (acc.defined())
      std::printf("  BC (%s): %.4f   motion beats: %lld\n", name, acc.value(), (long long)beats);
    else
      std::printf("  BC (%s): n/a (%s)   motion beats: %lld\n", name,
                  beats == 0 ? "no motion beats" : "no audio onsets", (long long)beats);
  };
  std::printf("threshold %.3f, sigma 0.1 s\n", a.threshold);
  line("angles + mean dir vec", r.with_mean, r.beats_with_mean);
  line("angles without mean", r.without_mean, r.beats_without_mean);
  if (a.sweep) {
    std::printf("  threshold  with mean   without mean\n");
    for (const auto& p : r.sweep)
      std::printf("  %.2f       %-10s  %s\n", p.threshold,
                  p.with_mean.defined() ? std::to_string(p.with_mean.value()).substr(0, 6).c_str() : "n/a",
                  p.without_mean.defined() ? std::to_string(p.without_mean.value()).substr(0, 6).c_str() : "n/a");
    write_sweep_files(a.out, r.sweep, "BC vs. threshold — " + fs::path(a.motion).filename().string());
  }
  if (a.json) {
    ensure_dir(a.out);
    const std::string p = join(a.out, "motion_bc.json");
    write_file_atomic(p, [&](std::ostream& os) { os << r.to_json().dump(2) << "\n"; });
    std::printf("wrote %s\n", p.c_str());
  }
  return 0;
}

Command evaluate_motion_cmd(
    "evaluate-motion",
    {"--motion FILE --audio FILE [--bc-sweep] [--out DIR]",
     "Beat Consistency of any motion against its audio (any audio or video file)",
     "ha2g evaluate-motion --motion out/gestures.json --audio talk.m4a"},
    "Beat Consistency of any motion against its audio: our gestures.json, or an .npy of keypoints (T x 43 x 3)\n"
    "or normalized vectors (T x 126). Prints BC with both angle variants and the numbers of motion and audio\n"
    "beats; the whole sequence is scored at once (onsets after the motion's end are not counted).",
    [](CLI::App& app) {
      auto a = std::make_shared<MotionArgs>();
      app.add_option("--motion", a->motion, "gestures.json or .npy")->required();
      app.add_option("--audio", a->audio, "the speech it goes with (any audio or video file, any rate)")->required();
      a->fps_opt = app.add_option("--fps", a->fps, "motion frame rate (default: the file's, .npy: 15)");
      app.add_flag("--bc-sweep", a->sweep, "BC at thresholds 0.01..0.30: bc_sweep.csv and bc_sweep.png in --out");
      app.add_option("--threshold", a->threshold, "motion-beat threshold")->default_val(0.03);
      app.add_option("--out", a->out, "output folder for --bc-sweep / --json files")->default_val(".");
      app.add_flag("--json", a->json, "also write <out>/motion_bc.json");
      app.add_option("--resampler", a->resampler, "resampy (librosa 0.8.1, default) | resampy-0.4.2 | soxr_hq")
          ->default_val("resampy");
      return [a]() { return run_evaluate_motion(*a); };
    });

}  // namespace
}  // namespace ha2g::cli
