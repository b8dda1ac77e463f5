// `ha2g dataset build|info|synth`: build a dataset from clips, show one, or make the synthetic test corpus.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli/asr_args.h"
#include "cli/command.h"
#include "common/error.h"
#include "data/beat2.h"
#include "data/build.h"
#include "data/store.h"
#include "data/synth.h"
#include "data/verify.h"

namespace ha2g::cli {
namespace {
namespace fs = std::filesystem;

void print_counts(const char* title, const nlohmann::json& j) {
  if (!j.is_object() || j.empty()) {
    std::printf("%s: none\n", title);
    return;
  }
  std::printf("%s:", title);
  for (auto it = j.begin(); it != j.end(); ++it) std::printf(" %s %lld;", it.key().c_str(), (long long)it.value().get<int64_t>());
  std::printf("\n");
}

void print_report(const nlohmann::json& r) {
  const auto& c = r["clips"];
  std::printf("clips: %lld in the manifest", (long long)c.value("total", int64_t(0)));
  if (c.contains("used"))
    std::printf(", used train %lld / val %lld / test %lld", (long long)c["used"].value("train", int64_t(0)),
                (long long)c["used"].value("val", int64_t(0)), (long long)c["used"].value("test", int64_t(0)));
  std::printf("\n");
  print_counts("rejected clips", r.value("rejected_clips", nlohmann::json::object()));
  const auto& w = r["windows"];
  std::printf("windows: %lld candidates", (long long)w.value("total", int64_t(0)));
  if (w.contains("stored"))
    std::printf(", stored train %lld / val %lld / test %lld", (long long)w["stored"].value("train", int64_t(0)),
                (long long)w["stored"].value("val", int64_t(0)), (long long)w["stored"].value("test", int64_t(0)));
  std::printf("\n");
  print_counts("rejected windows", r.value("rejected_windows", nlohmann::json::object()));
  if (r.contains("clips_outside_root") && r["clips_outside_root"].contains("paths") && !r["clips_outside_root"]["paths"].empty())
    std::printf("files outside the clips folder: %lld (first: %s)\n", (long long)r["clips_outside_root"].value("count", int64_t(0)),
                r["clips_outside_root"]["paths"][0].get<std::string>().c_str());
}

void print_vec(const char* name, const std::vector<double>& v, size_t n = 6) {
  std::printf("  %-14s (%zu)", name, v.size());
  for (size_t i = 0; i < std::min(n, v.size()); ++i) std::printf(" %.4f", v[i]);
  std::printf("%s\n", v.size() > n ? " …" : "");
}

struct BuildArgs {
  std::string clips, out, skeleton, normalize_with = "skeleton", resampler = "resampy";
  std::string from = "clips", root, speakers, bvh_map, smplx_model;
  int64_t max_clips = 0;
  bool beat2_additional = false;
  bool overwrite = false, quiet = false, no_window_filter = false, no_clip_filter = false, float32_audio = false;
  bool clips_root_only = false;
  double min_duration = 3.0;
  std::string words_from = "file";
  AsrArgs asr;
};

void add_build_options(CLI::App* b, BuildArgs& a) {
  b->add_option("--skeleton", a.skeleton, "ted_expressive | ted_gesture (default: from the joint count)");
  b->add_option("--normalize-with", a.normalize_with,
                "mean vectors for normalization and the pose filter: skeleton (published constants) | dataset");
  b->add_option("--resampler", a.resampler, "resampy (librosa 0.8.1, default) | resampy-0.4.2 | soxr_hq");
  b->add_option("--min-clip-seconds", a.min_duration, "clip filter: minimum duration (published 3 s, seed 5 s)");
  b->add_flag("--no-window-filter", a.no_window_filter, "keep windows the motion filters would reject");
  b->add_flag("--no-clip-filter", a.no_clip_filter, "keep clips the clip filters would reject");
  b->add_flag("--float32-audio", a.float32_audio, "mel from float32 audio and store float32 (published: float16)");
  b->add_flag("--overwrite", a.overwrite, "replace an existing dataset in --out");
  b->add_flag("--clips-root-only", a.clips_root_only,
              "refuse manifest paths that lead outside the clips folder (default: use them, list them in the report)");
  b->add_flag("-q,--quiet", a.quiet, "no progress output");
  b->add_option("--words-from", a.words_from,
                "window words: file (the manifest's, published) | asr (recognized from the audio: HA2G-ASR) | "
                "align (each clip's \"transcript\" aligned to its audio)")
      ->check(CLI::IsMember({"file", "asr", "align"}))
      ->default_val("file");
  add_asr_options(*b, a.asr);
  b->add_option("--bvh-map", a.bvh_map, "joint map for .bvh keypoint files (beat | zeggs | genea | ha2g | YAML; default: detected)");
  b->add_option("--smplx-model", a.smplx_model, "SMPL-X model .npz for .npz keypoint files (default: built-in rest skeleton)");
}

data::BuildOptions to_options(const BuildArgs& a) {
  data::BuildOptions o;
  o.skeleton = a.skeleton;
  o.normalize_with = a.normalize_with;
  o.resampler = a.resampler;
  o.clip_filter.min_duration_s = a.min_duration;
  o.window_filter.enabled = !a.no_window_filter;
  o.clip_filter.enabled = !a.no_clip_filter;
  o.audio_float16 = !a.float32_audio;
  o.overwrite = a.overwrite;
  o.clips_root_only = a.clips_root_only;
  o.progress = !a.quiet;
  o.words_from = a.words_from;
  o.asr = asr_options_from(a.asr, 0);
  o.bvh_map = a.bvh_map;
  o.smplx_model = a.smplx_model;
  return o;
}

int run_info(const std::string& dir, bool json) {
  auto ds = data::Dataset::open(dir);
  const auto& m = ds->meta();
  if (json) {
    nlohmann::json j{{"dir", dir},
                     {"skeleton", m.skeleton},
                     {"splits", {{"train", m.split_sizes[0]}, {"val", m.split_sizes[1]}, {"test", m.split_sizes[2]}}},
                     {"words", m.words.size()},
                     {"speakers", m.speakers.size()},
                     {"stats", {{"mean_pose", m.stats.mean_pose},
                                {"mean_dir_vec", m.stats.mean_dir_vec},
                                {"avg_angle", m.stats.avg_angle},
                                {"var_angle", m.stats.var_angle},
                                {"change_angle", m.stats.change_angle},
                                {"n_frames", m.stats.n_frames},
                                {"n_windows", m.stats.n_windows}}},
                     {"build_report", m.build_report}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("dataset %s (format %s v%d, skeleton %s)\n", dir.c_str(), m.format.c_str(), m.version, m.skeleton.c_str());
  std::printf("windows: train %lld, val %lld, test %lld (%lld frames each, stride %lld, %.0f fps)\n",
              (long long)m.split_sizes[0], (long long)m.split_sizes[1], (long long)m.split_sizes[2],
              (long long)m.geometry.window_frames, (long long)m.geometry.stride, m.geometry.fps);
  std::printf("vocabulary: %lld words (4 special); speakers: %lld (row 0 reserved)\n", (long long)m.words.size(),
              (long long)m.speakers.size());
  std::printf("statistics (train: %lld raw frames, %lld windows):\n", (long long)m.stats.n_frames,
              (long long)m.stats.n_windows);
  print_vec("mean_pose", m.stats.mean_pose);
  print_vec("mean_dir_vec", m.stats.mean_dir_vec);
  print_vec("avg_angle", m.stats.avg_angle);
  print_vec("var_angle", m.stats.var_angle);
  print_vec("change_angle", m.stats.change_angle);
  std::printf("normalized with: %s\n",
              m.build_report.contains("options") ? m.build_report["options"].value("normalize_with", "?").c_str() : "?");
  if (m.build_report.contains("clips")) print_report(m.build_report);
  return 0;
}

Command cmd("dataset",
    {"build --clips DIR | --from beat2 ROOT --out DIR [--words-from file|asr|align] | info DIR | verify DIR | synth --out DIR [--minutes M] [--speakers S] [--seed N]",
     "LMDB datasets of training windows: build from clips (wav + keypoints .npy/.bvh/SMPL-X .npz + words, or words recognized / aligned from the audio) or from BEAT2's folder, inspect, verify every record, or synthesize a test corpus",
     "ha2g dataset synth --out synth --minutes 2 --speakers 2 --seed 1"},
            "Build, inspect or synthesize datasets (LMDB of 42-frame windows; see docs/datasets.md).\n"
            "  build --clips DIR --out DIR   from a folder with clips.jsonl (wav + keypoints .npy/.bvh/.npz + words per clip)\n"
            "  build --from beat2 ROOT --out DIR   from BEAT2 as distributed (smplxflame_30, wave16k, textgrid, split CSV)\n"
            "  info DIR                      sizes, vocabulary, statistics and the build report\n"
            "  verify DIR                    read and check every record (do this before trusting a dataset from elsewhere)\n"
            "  synth --out DIR               a synthetic speech+gesture test corpus (espeak-ng), then built",
            [](CLI::App& app) {
              app.require_subcommand(1);
              auto ba = std::make_shared<BuildArgs>();
              CLI::App* b = app.add_subcommand("build", "Build a dataset from a folder of clips (clips.jsonl)");
              b->add_option("--clips", ba->clips, "folder with clips.jsonl");
              b->add_option("--from", ba->from, "clips (default: --clips DIR) | beat2 (ROOT laid out like BEAT2; docs/datasets.md)")
                  ->check(CLI::IsMember({"clips", "beat2"}));
              b->add_option("root", ba->root, "with --from beat2: the BEAT2 folder (beat_english_v2.0.0)");
              b->add_option("--speakers", ba->speakers, "with --from beat2: speaker numbers to take, e.g. 2,4");
              b->add_option("--max-clips", ba->max_clips, "with --from beat2: at most N takes per split")->check(CLI::Range(0, 1000000));
              b->add_flag("--beat2-additional", ba->beat2_additional, "with --from beat2: also train on the 'additional' takes");
              b->footer("Example: ha2g dataset build --from beat2 beat_english_v2.0.0 --speakers 2 --out beat2_scott");
              b->add_option("--out", ba->out, "output dataset folder")->required();
              add_build_options(b, *ba);

              auto info_dir = std::make_shared<std::string>();
              auto info_json = std::make_shared<bool>(false);
              CLI::App* inf = app.add_subcommand("info", "Print a dataset's sizes and statistics");
              inf->add_option("dir", *info_dir, "dataset folder")->required();
              inf->add_flag("--json", *info_json, "machine-readable output");

              auto verify_dir = std::make_shared<std::string>();
              auto verify_quiet = std::make_shared<bool>(false);
              CLI::App* ver = app.add_subcommand(
                  "verify",
                  "Check a dataset completely: its LMDB structure, metadata and every record (sizes, finite values,\n"
                  "vocabulary indices, word slots). A dataset from elsewhere is trusted input only after it passes.\n"
                  "Example: ha2g dataset verify downloaded/ted_expressive_train");
              ver->add_option("dir", *verify_dir, "dataset folder")->required();
              ver->add_flag("-q,--quiet", *verify_quiet, "no progress bar");

              auto so = std::make_shared<data::SynthOptions>();
              auto sa = std::make_shared<BuildArgs>();
              auto clips_only = std::make_shared<bool>(false);
              CLI::App* sy = app.add_subcommand(
                  "synth", "Synthetic test corpus: espeak-ng speech + speech-driven gestures → OUT/clips, built into OUT/dataset");
              sy->add_option("--out", sa->out, "output folder")->required();
              sy->add_option("--minutes", so->minutes, "total speech (minutes)")->check(CLI::Range(0.05, 600.0));
              sy->add_option("--speakers", so->speakers, "speakers (voice/rate/pitch/gesture style)")->check(CLI::Range(1, 64));
              sy->add_option("--seed", so->seed, "random seed (the corpus is deterministic for a seed)");
              sy->add_option("--clip-seconds", so->clip_seconds, "approximate clip length")->check(CLI::Range(4.0, 120.0));
              sy->add_flag("--clips-only", *clips_only, "write the clips but do not build the dataset");
              sy->add_flag("--overwrite", sa->overwrite, "replace existing output");
              sy->add_flag("-q,--quiet", sa->quiet, "no progress output");

              return [=, &app]() -> int {
                if (b->parsed() && ba->from == "beat2") {
                  require(!ba->root.empty() && ba->clips.empty(), "--from beat2", "give the BEAT2 folder as ROOT (and no --clips)");
                  data::Beat2Options bo;
                  if (!ba->speakers.empty()) bo.speakers = data::parse_speaker_list(ba->speakers);
                  bo.max_clips = ba->max_clips;
                  bo.additional = ba->beat2_additional;
                  auto listing = data::beat2_clips(ba->root, bo);
                  std::printf("BEAT2 %s: %lld takes listed, %zu used (train %lld / val %lld / test %lld)\n", ba->root.c_str(),
                              (long long)listing.report["takes"].get<int64_t>(), listing.clips.size(),
                              (long long)listing.report["used"]["train"].get<int64_t>(),
                              (long long)listing.report["used"]["val"].get<int64_t>(),
                              (long long)listing.report["used"]["test"].get<int64_t>());
                  print_counts("skipped takes", listing.report["skipped"]);
                  auto report = data::build_dataset(listing.clips, ba->root, ba->out, to_options(*ba));
                  print_report(report);
                  std::printf("dataset written to %s\n", ba->out.c_str());
                  return 0;
                }
                if (b->parsed()) {
                  require(!ba->clips.empty() && ba->root.empty(), "dataset build", "give --clips DIR (or --from beat2 ROOT)");
                  auto report = data::build_dataset(ba->clips, ba->out, to_options(*ba));
                  print_report(report);
                  std::printf("dataset written to %s\n", ba->out.c_str());
                  return 0;
                }
                if (inf->parsed()) return run_info(*info_dir, *info_json);
                if (ver->parsed()) {
                  auto rep = data::verify_dataset(*verify_dir, !*verify_quiet);
                  for (const auto& p : rep.problems) std::fprintf(stderr, "error: %s\n", p.c_str());
                  if (rep.bad > int64_t(rep.problems.size()))
                    std::fprintf(stderr, "error: ... and %lld more bad records\n", (long long)(rep.bad - int64_t(rep.problems.size())));
                  std::printf("%s\n", rep.line().c_str());
                  return rep.ok() ? 0 : 1;
                }
                if (sy->parsed()) {
                  const std::string clips = (fs::path(sa->out) / "clips").string();
                  so->progress = !sa->quiet;
                  so->overwrite = sa->overwrite;
                  auto sr = data::synth_corpus(clips, *so);
                  std::printf("synthetic corpus: %s\n", sr.summary().c_str());
                  if (*clips_only) return 0;
                  BuildArgs a = *sa;
                  auto opt = to_options(a);
                  const std::string out = (fs::path(sa->out) / "dataset").string();
                  auto report = data::build_dataset(clips, out, opt);
                  print_report(report);
                  std::printf("dataset written to %s\n", out.c_str());
                  return 0;
                }
                (void)app;
                return 2;
              };
            });

}  // namespace
}  // namespace ha2g::cli
