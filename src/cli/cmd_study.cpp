// `ha2g study`: the user-study kit. `make` renders blinded, shuffled side-by-side videos of several methods
// (HA2G, the baselines, the ground truth) with the speech, one HTML form per participant and the key;
// `score` un-blinds the answer CSVs and gives mean ± 95 % CI per method and question and Wilcoxon tests.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>

#include "cli/any_model.h"
#include "cli/command.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/runtime.h"
#include "common/seeds.h"
#include "data/loader.h"
#include "data/store.h"
#include "infer/generate.h"
#include "infer/generate_baseline.h"
#include "media/audio_input.h"
#include "study/make.h"
#include "study/score.h"

namespace ha2g::cli {
namespace {
namespace fs = std::filesystem;

struct MakeArgs {
  std::vector<std::string> models, audio;
  std::string data, split = "test", out = "study", key_out, device = "cpu", codec = "h264", bone_lengths = "published";
  int64_t clips = 0, participants = 1;
  uint64_t seed = 0;
  int width = 320, height = 360, threads = 0;
  double duration = -1;
  bool no_ground_truth = false, overwrite = false, quiet = false;
};

// Dataset windows → the motion of each row, denormalized with the dataset's mean vectors (every method and
// the ground truth alike, so nothing but the motion tells them apart).
std::vector<Motion> window_motions(const torch::Tensor& normalized, const Skeleton& sk, const torch::Tensor& shift,
                                   double fps, BoneLengths lengths) {
  std::vector<Motion> out;
  const auto n = normalized.to(torch::kCPU, torch::kFloat32);
  for (int64_t i = 0; i < n.size(0); ++i) out.push_back(motion_from_normalized(n[i] + shift, sk, fps, lengths));
  return out;
}

int run_make(const MakeArgs& a) {
  require(!a.models.empty(), "--models", "no model given");
  require(a.data.empty() != a.audio.empty(), "study make", "give either --data DIR or --audio FILES");
  use_all_cores(a.threads);
  reuse_freed_memory();
  const torch::Device dev = parse_device(a.device);
  const BoneLengths lengths = parse_bone_lengths(a.bone_lengths);
  torch::NoGradGuard ng;
  study::StudyMakeOptions o;
  o.participants = a.participants;
  o.seed = a.seed;
  o.key_out = a.key_out;
  o.overwrite = a.overwrite;
  o.draw.width = a.width;
  o.draw.height = a.height;
  o.video.codec = a.codec;
  o.progress = !a.quiet;
  study::check_study_outputs(a.out, o);  // before any generation

  std::vector<std::string> methods, sources;
  std::vector<study::StudyClip> clips;
  std::set<std::string> labels;
  auto add_method = [&](const std::string& label, const std::string& source) {
    methods.push_back(label);
    sources.push_back(source);
    if (!a.quiet) std::fprintf(stderr, "study: %s%s%s\n", label.c_str(), source.empty() ? "" : " ", source.c_str());
  };

  if (!a.data.empty()) {
    // The same dataset windows for every method, with their ground-truth seed poses (the evaluation protocol).
    auto ds = data::Dataset::open(a.data);
    const int split = data::split_index(a.split);
    require(a.clips >= 1, "--clips", "give the number of dataset windows to show (--clips N)");
    const std::vector<int64_t> chosen = study::choose_items(ds->size(split), a.clips, a.seed);
    const Skeleton& sk = ds->skeleton();
    const double fps = ds->meta().geometry.fps;
    torch::Tensor shift = torch::zeros({sk.pose_dim()});
    const auto& nm = ds->meta().norm_mean_dir_vec;
    if (int64_t(nm.size()) == sk.pose_dim())
      for (int64_t d = 0; d < sk.pose_dim(); ++d) shift[d] = float(nm[size_t(d)] - sk.mean_dir_vec[size_t(d)]);
    std::vector<data::Sample> plain;
    for (int64_t i : chosen) {
      plain.push_back(ds->sample(split, i));
      study::StudyClip c;
      c.source = {{"dataset", ds->dir()}, {"split", a.split}, {"index", i}, {"vid", plain.back().vid},
                  {"start_time", plain.back().start_time}, {"end_time", plain.back().end_time}};
      const auto au = plain.back().audio.contiguous();
      c.audio16k.assign(au.data_ptr<float>(), au.data_ptr<float>() + au.numel());
      clips.push_back(std::move(c));
    }
    for (const auto& spec : a.models) {
      const std::string path = model_spec_path(spec);
      AnyModel m = load_any_model(path, dev);
      const ModelConfig& cfg = m.config();
      require(config_skeleton(cfg).name == sk.name, path,
              "the model is for skeleton '" + config_skeleton(cfg).name + "', the dataset has '" + sk.name + "'");
      add_method(model_spec_label(spec, cfg.model, labels), path);
      const auto vocab = eval::model_word_vocab(cfg, *ds, m.info().words);
      // Every method draws its speakers and ε from the same stream, in batches of the config's eval size.
      auto gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(a.seed, SeedStream::kStudy, 2));
      const size_t bs = size_t(std::max<int64_t>(1, cfg.eval_batch_size));
      for (size_t first = 0; first < chosen.size(); first += bs) {
        const std::vector<int64_t> part(chosen.begin() + long(first), chosen.begin() + long(std::min(chosen.size(), first + bs)));
        std::vector<data::Sample> samples;
        for (int64_t i : part) samples.push_back(ds->sample(split, i, vocab.get()));
        const data::Batch b = data::Loader::collate(samples, part);
        const torch::Tensor out = m.baseline ? eval::generate_baseline_eval_batch(m.base.model, b, gen, -1, dev)
                                             : eval::generate_eval_batch(m.ha2g.model, b, gen, cfg.quirks, -1, dev).final_out();
        auto ms = window_motions(out, sk, shift, fps, lengths);
        for (size_t k = 0; k < ms.size(); ++k) clips[first + k].motions.push_back(std::move(ms[k]));
      }
    }
    if (!a.no_ground_truth) {
      add_method("Ground truth", "");
      const data::Batch b = data::Loader::collate(plain, chosen);
      auto ms = window_motions(b.poses, sk, shift, fps, lengths);
      for (size_t c = 0; c < clips.size(); ++c) clips[c].motions.push_back(std::move(ms[c]));
    }
  } else {
    // Speech files: the long-audio generation of each model (HA2G or a baseline), no transcript.
    const int64_t n = a.clips > 0 ? a.clips : int64_t(a.audio.size());
    const std::vector<int64_t> chosen = study::choose_items(int64_t(a.audio.size()), n, a.seed);
    for (int64_t i : chosen) {
      media::AudioInput in;
      in.path = a.audio[size_t(i)];
      in.read.window.duration_s = a.duration;
      study::StudyClip c;
      c.source = {{"audio", in.path}};
      if (a.duration > 0) c.source["duration"] = a.duration;
      c.audio16k = media::load_audio_input(in);
      require(!c.audio16k.empty(), in.path, "no speech samples");
      clips.push_back(std::move(c));
    }
    for (const auto& spec : a.models) {
      const std::string path = model_spec_path(spec);
      AnyModel m = load_any_model(path, dev);
      const ModelConfig& cfg = m.config();
      add_method(model_spec_label(spec, cfg.model, labels), path);
      const Skeleton& sk = config_skeleton(cfg);
      for (size_t c = 0; c < clips.size(); ++c) {
        GenerateOptions g;
        g.quirks = cfg.quirks;
        g.seed = derive_seed(a.seed, SeedStream::kStudy, 3 + c);
        g.word_index = make_word_index(m.info().words);
        const GenerateResult r = m.baseline ? generate_baseline_from_audio(m.base.model, clips[c].audio16k, g)
                                            : generate_from_audio(m.ha2g.model, clips[c].audio16k, g);
        clips[c].motions.push_back(
            motion_from_normalized(r.normalized, sk, double(cfg.motion_resampling_framerate), lengths));
      }
    }
  }

  const study::StudyMakeReport r = study::make_study(a.out, methods, sources, clips, o);
  std::printf("study %s: %zu clips x %zu methods, %lld participants, %lld videos in %s\n", r.key.study_id.c_str(),
              clips.size(), methods.size(), (long long)a.participants, (long long)r.videos, a.out.c_str());
  std::printf("pages: %s/<participant>/index.html (index: %s/index.html)\n", a.out.c_str(), a.out.c_str());
  std::printf("key: %s (keep it from the participants)\n", r.key_path.c_str());
  return 0;
}

struct ScoreArgs {
  std::vector<std::string> answers;
  std::string key, out = "study_scores";
  int64_t exact_max_n = 50;
};

int run_score(const ScoreArgs& a) {
  const study::StudyKey key = study::read_key(a.key);
  const auto answers = study::read_answers(a.answers, key);
  study::WilcoxonOptions wo;
  wo.exact_max_n = a.exact_max_n;
  const study::StudyScores s = study::score_study(key, answers, wo);
  ensure_dir(a.out);
  auto at = [&](const char* name) { return (fs::path(a.out) / name).string(); };
  const std::string md = study::scores_markdown(s);
  write_bytes_atomic(at("scores.md"), md);
  write_bytes_atomic(at("scores.csv"), study::scores_csv(s));
  write_bytes_atomic(at("wilcoxon.csv"), study::pairs_csv(s));
  write_bytes_atomic(at("scores.json"), study::scores_json(s).dump(2) + "\n");
  std::printf("%s", md.c_str());
  for (const char* f : {"scores.md", "scores.csv", "wilcoxon.csv", "scores.json"}) std::printf("wrote %s\n", at(f).c_str());
  return 0;
}

Command study_cmd(
    "study",
    {"make --models A,B,... (--data DIR [--split test] | --audio F1,F2,...) --clips N --out DIR [--participants P] [--seed S] | "
     "score ANSWERS.csv... --key KEY.json [--out DIR]",
     "user study: blinded, shuffled side-by-side videos of the methods with the speech, an offline HTML form per "
     "participant and the key; then mean ± 95 % CI per method and question and Wilcoxon tests from the answers",
     "ha2g study make --models ha2g=run1/best.safetensors,s2g=s2g/best.safetensors --data synth --clips 10 --participants 24 --out study\n"
     "ha2g study score study/answers/*.csv --key study/key/key.json --out study_scores"},
    "The user study of the seed's §10 (docs/evaluation.md, \"User study\").\n"
    "  make   N clips (dataset windows of --split, or --audio files) generated by every model (+ the ground truth\n"
    "         with --data), rendered side by side with the speech; per participant and clip the methods' places\n"
    "         (A, B, C, ...) are shuffled from --seed. Writes OUT/<participant>/index.html (the form: the seed's\n"
    "         instructions, 1-5 ratings of naturalness, smoothness, synchrony; answers downloaded as CSV) with\n"
    "         OUT/<participant>/<clip>.mp4, OUT/index.html, and the key OUT/key/key.json (or --key-out).\n"
    "  score  un-blinds answer CSVs with the key: mean ± 95 % CI per method and question, pairwise Wilcoxon\n"
    "         signed-rank tests (paired per participant x clip); OUT/scores.md, scores.csv, wilcoxon.csv, scores.json.",
    [](CLI::App& app) {
      app.require_subcommand(1);
      auto m = std::make_shared<MakeArgs>();
      CLI::App* mk = app.add_subcommand("make", "Render the blinded videos, the participants' forms and the key");
      mk->add_option("--models", m->models, "model files, comma-separated; LABEL=FILE names a method")
          ->required()
          ->delimiter(',');
      mk->add_option("--data", m->data, "built dataset folder: its windows are the clips (with the ground truth)");
      mk->add_option("--split", m->split, "val | test | train")->default_val("test")
          ->check(CLI::IsMember({"val", "test", "train"}));
      mk->add_option("--audio", m->audio, "speech files, comma-separated: each one a clip")->delimiter(',');
      mk->add_option("--duration", m->duration, "with --audio: use the first S seconds of each file")->check(CLI::PositiveNumber);
      mk->add_option("--clips", m->clips, "number of clips (with --audio default: every file)")->check(CLI::Range(int64_t(1), int64_t(100000)));
      mk->add_option("--participants", m->participants, "participants (one shuffle, form and video set each)")
          ->default_val(1)->check(CLI::Range(int64_t(1), int64_t(10000)));
      mk->add_option("--seed", m->seed, "random seed of the clip choice, the shuffles and the generation")->default_val(0);
      mk->add_option("--out", m->out, "study folder")->default_val("study");
      mk->add_option("--key-out", m->key_out, "where the key goes (default OUT/key/key.json)");
      mk->add_flag("--overwrite", m->overwrite, "replace an existing study folder / key");
      mk->add_flag("--no-ground-truth", m->no_ground_truth, "with --data: leave the ground truth out");
      mk->add_option("--width", m->width, "panel width")->default_val(320)->check(CLI::Range(16, 4096));
      mk->add_option("--height", m->height, "panel height")->default_val(360)->check(CLI::Range(16, 4096));
      mk->add_option("--codec", m->codec, "h264 (what browsers play) | mpeg4 | auto")->default_val("h264");
      mk->add_option("--bone-lengths", m->bone_lengths, "published | rigid (the same for every method)")->default_val("published");
      mk->add_option("--device", m->device, "cpu | cuda | cuda:N")->default_val("cpu");
      mk->add_option("--threads", m->threads, "CPU threads (0 = all cores)")->default_val(0);
      mk->add_flag("-q,--quiet", m->quiet, "no progress output");
      mk->footer("Example: ha2g study make --models ha2g=best.safetensors,trimodal=tri.safetensors --data synth --clips 8 --out study");

      auto s = std::make_shared<ScoreArgs>();
      CLI::App* sc = app.add_subcommand("score", "Un-blind answer CSVs: mean ± 95 % CI per method and question, Wilcoxon tests");
      sc->add_option("answers", s->answers, "answer CSV files (downloaded from the forms)")->required();
      sc->add_option("--key", s->key, "the study's key.json")->required();
      sc->add_option("--out", s->out, "output folder")->default_val("study_scores");
      sc->add_option("--exact-max-n", s->exact_max_n, "exact Wilcoxon p-values up to this many non-zero pairs without ties")
          ->default_val(50)->check(CLI::Range(int64_t(0), int64_t(1000)));
      sc->footer("Example: ha2g study score study/answers/*.csv --key study/key/key.json");
      return [=]() -> int {
        if (mk->parsed()) return run_make(*m);
        return run_score(*s);
      };
    });

}  // namespace
}  // namespace ha2g::cli
