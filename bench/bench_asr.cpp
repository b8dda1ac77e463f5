// Benchmark: quality and speed of speech recognition and forced alignment on real speech with reference
// word TextGrids (../shared/data/speech: three BEAT2 takes and the praatIO sentence), and what recognized
// words cost at the gesture level (mean |Δ dir vec| against generating with the reference words).
// Usage: bench_asr [--data DIR | --clip AUDIO:TEXTGRID ...] [--threads N] [--model M] [--gestures 0|1] [--json OUT.json]
// The audio is read as `generate` reads it (any audio or video file).
// Targets (issue #15): alignment median |Δstart| ≤ 0.05 s, p90 ≤ 0.15 s; recognition faster than 2× real time.
#include <sys/resource.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "asr/transcribe.h"
#include "asr/wer.h"
#include "audio/audio.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/runtime.h"
#include "infer/generate.h"
#include "media/audio_input.h"
#include "modelfile/model_file.h"
#include "text/words.h"

using namespace ha2g;
namespace fs = std::filesystem;

namespace {

struct Item {
  std::string name, wav, textgrid;  // wav: any audio or video file
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t i = size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::vector<std::string> norm(const std::vector<Word>& w) {
  std::vector<std::string> out;
  for (const auto& x : w) out.push_back(normalize_word(x.word));
  return out;
}

// Generation with one word list; same model, speaker and seed for every list.
torch::Tensor gestures(LoadedModel& lm, const std::vector<float>& x, const std::vector<Word>& words) {
  GenerateOptions g;
  g.quirks = lm.config.quirks;
  g.speaker = 1;
  g.seed = 0;
  g.words = words;
  g.word_index = make_word_index(lm.info.words);
  torch::InferenceMode guard;
  return generate_from_audio(lm.model, x, g).normalized;
}

// CPU seconds of this process (all threads): on a shared machine wall time says little.
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double mean_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  const int64_t n = std::min(a.size(0), b.size(0));
  return (a.narrow(0, 0, n) - b.narrow(0, 0, n)).abs().mean().item<double>();
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = "../shared/data/speech", model, json_out;
  std::vector<std::string> clips;
  int threads = 0;
  int do_gestures = 1;
  CLI::App app{"Speech recognition and forced alignment against reference word TextGrids: WER, alignment error\n"
               "quantiles, time and CPU per second of audio, and the gesture-level cost of recognized words."};
  app.add_option("--data", data, "folder of the default clips (three BEAT2 takes, the praatIO sentence)")
      ->capture_default_str();
  app.add_option("--clip", clips, "AUDIO:TEXTGRID instead of the default clips (any audio or video file; repeatable)");
  app.add_option("--threads", threads, "decoders in parallel (0 = all cores, at most 4)")->capture_default_str();
  app.add_option("--model", model, "model for the gesture-level comparison (default: the default model)");
  app.add_option("--gestures", do_gestures, "1 = compare gestures generated with each word list, 0 = skip")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1}));
  app.add_option("--json", json_out, "write the per-clip report here");
  app.footer("\nExample:\n  build/bench/bench_asr --data ../shared/data/speech --threads 2 --json asr.json");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<Item> items = {
        {"2_scott_0_2_2", data + "/2_scott_0_2_2.wav", data + "/2_scott_0_2_2.TextGrid"},
        {"2_scott_0_3_3", data + "/2_scott_0_3_3.wav", data + "/2_scott_0_3_3.TextGrid"},
        {"2_scott_0_4_4", data + "/2_scott_0_4_4.wav", data + "/2_scott_0_4_4.TextGrid"},
        {"praatio_bobby", data + "/praatio_bobby.wav", data + "/praatio_bobby_words.TextGrid"},
    };
    if (!clips.empty()) {
      items.clear();
      for (const std::string& c : clips) {
        const size_t colon = c.rfind(':');
        require(colon != std::string::npos && colon > 0 && colon + 1 < c.size(), "--clip", "expected AUDIO:TEXTGRID, got '" + c + "'");
        items.push_back({fs::path(c.substr(0, colon)).stem().string(), c.substr(0, colon), c.substr(colon + 1)});
      }
    }
    asr::AsrOptions o;
    if (threads > 0) o.threads = threads;
    use_all_cores(threads);
    LoadedModel lm;
    if (do_gestures) lm = load_model_file(model.empty() ? default_model_path() : model);

    nlohmann::json report = nlohmann::json::array();
    int64_t edits = 0, ref_words = 0;
    double audio_total = 0, asr_total = 0, align_total = 0, cpu_asr = 0, cpu_align = 0;
    std::vector<double> all_err;
    std::printf("| clip | audio s | words | WER | recog. s/s | align median | align p90 | interpolated | align s/s | "
                "Δdir asr | Δdir aligned | Δdir none |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const Item& it : items) {
      require(fs::exists(it.wav) && fs::exists(it.textgrid), it.wav, "missing (this benchmark needs ../shared)");
      media::AudioInput in;
      in.path = it.wav;
      const std::vector<float> x = media::load_audio_input(in);
      const std::vector<Word> ref = load_words(it.textgrid);
      WordReadOptions raw;
      raw.normalize = false;  // the transcript as written ("you're"): the aligner's own spelling rules apply
      const std::vector<Word> ref_raw = load_words(it.textgrid, raw);
      std::vector<std::string> tokens;
      for (const Word& w : ref_raw) tokens.push_back(w.word);

      const double c0 = cpu_seconds();
      const asr::Transcript rec = asr::recognize(x, o);
      const double c1 = cpu_seconds();
      const asr::WordErrors e = asr::word_errors(norm(ref), norm(rec.model_words()));
      const asr::Transcript al = asr::align(x, tokens, o, false, &rec);
      const double c2 = cpu_seconds();
      cpu_asr += c1 - c0;
      cpu_align += c2 - c0;
      require(al.words.size() == ref_raw.size(), it.name, "aligned word count differs from the reference");
      std::vector<double> err;
      for (size_t i = 0; i < ref_raw.size(); ++i) err.push_back(std::fabs(al.words[i].start - ref_raw[i].start));
      all_err.insert(all_err.end(), err.begin(), err.end());
      edits += e.substitutions + e.deletions + e.insertions;
      ref_words += e.ref;
      audio_total += rec.audio_seconds;
      asr_total += rec.compute_seconds;
      // The aligner needs the recognition first (its anchors): its time is both.
      align_total += rec.compute_seconds + al.compute_seconds;

      double d_asr = NAN, d_al = NAN, d_none = NAN;
      if (do_gestures) {
        const torch::Tensor g_ref = gestures(lm, x, ref);
        d_asr = mean_abs_diff(gestures(lm, x, rec.model_words()), g_ref);
        d_al = mean_abs_diff(gestures(lm, x, al.model_words()), g_ref);
        d_none = mean_abs_diff(gestures(lm, x, {}), g_ref);
      }
      std::printf("| %s | %.1f | %zu | %.3f | %.3f | %.3f | %.3f | %lld | %.3f | %.4f | %.4f | %.4f |\n", it.name.c_str(),
                  rec.audio_seconds, ref.size(), e.wer(), rec.compute_seconds / rec.audio_seconds, quantile(err, 0.5),
                  quantile(err, 0.9), (long long)al.n_interpolated, (rec.compute_seconds + al.compute_seconds) / al.audio_seconds, d_asr, d_al,
                  d_none);
      std::fflush(stdout);
      report.push_back({{"clip", it.name},
                        {"audio_seconds", rec.audio_seconds},
                        {"reference_words", ref.size()},
                        {"wer", e.wer()},
                        {"substitutions", e.substitutions},
                        {"deletions", e.deletions},
                        {"insertions", e.insertions},
                        {"recognition_seconds", rec.compute_seconds},
                        {"alignment_seconds", rec.compute_seconds + al.compute_seconds},
                        {"align_median_s", quantile(err, 0.5)},
                        {"align_p90_s", quantile(err, 0.9)},
                        {"align_max_s", quantile(err, 1.0)},
                        {"interpolated", al.n_interpolated},
                        {"heard", al.heard},
                        {"gesture_mean_abs_diff_asr", d_asr},
                        {"gesture_mean_abs_diff_aligned", d_al},
                        {"gesture_mean_abs_diff_no_words", d_none},
                        {"warnings", rec.warnings}});
    }
    const double wer = double(edits) / double(std::max<int64_t>(1, ref_words));
    std::printf("\nall: %.1f s of audio, %lld reference words: WER %.3f; recognition %.3f s per s of audio (%.1fx real "
                "time); alignment median %.3f s, p90 %.3f s, %.3f s per s of audio (recognition included)\n",
                audio_total, (long long)ref_words, wer, asr_total / audio_total, audio_total / asr_total,
                quantile(all_err, 0.5), quantile(all_err, 0.9), align_total / audio_total);
    std::printf("CPU time (all threads): recognition %.3f s, alignment %.3f s per s of audio\n", cpu_asr / audio_total,
                cpu_align / audio_total);
    if (!json_out.empty())
      write_bytes_atomic(json_out, nlohmann::json{{"clips", report},
                                                  {"wer", wer},
                                                  {"recognition_seconds_per_second", asr_total / audio_total},
                                                  {"alignment_seconds_per_second", align_total / audio_total},
                                                  {"recognition_cpu_seconds_per_second", cpu_asr / audio_total},
                                                  {"alignment_cpu_seconds_per_second", cpu_align / audio_total},
                                                  {"align_median_s", quantile(all_err, 0.5)},
                                                  {"align_p90_s", quantile(all_err, 0.9)},
                                                  {"options", asr::asr_options_to_json(o)}}
                                           .dump(1));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
