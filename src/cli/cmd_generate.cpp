// `ha2g generate` (speech file → gestures) and `ha2g say` (text → espeak-ng speech → gestures).
#include <cstdio>
#include <filesystem>
#include <memory>

#include "app/words.h"
#include "audio/audio.h"
#include "cli/asr_args.h"
#include "cli/audio_args.h"
#include "cli/command.h"
#include "common/atomic_file.h"
#include "common/runtime.h"
#include "media/video_input.h"
#include "app/pipeline.h"
#include "text/tts.h"
#include "text/words.h"

namespace ha2g::cli {
namespace {

struct CommonArgs {
  PipelineOptions p;
  std::string formats = "json,npy,bvh,mp4", bone_lengths = "published";
  bool quiet = false, no_trim = false;
  int threads = 0;
};

void add_common(CLI::App& app, CommonArgs& a) {
  app.add_option("--model", a.p.model_path,
                 "model file (.safetensors); default: $HA2G_MODEL or models/ha2g_default.safetensors beside the "
                 "executable or in the source tree");
  app.add_option("--speaker", a.p.speaker, "speaker (style) id, a speaker name of the model, or random")
      ->default_val("random");
  app.add_option("--seed-poses", a.p.seed_poses_path,
                 "gestures.json or .npy (keypoints T×43×3 or normalized T×126): its last 4 frames seed the start");
  app.add_option("--seed", a.p.seed, "random seed (speaker draw and the speaker-VAE epsilon)")->default_val(0);
  app.add_option("--out", a.p.out_dir, "output folder")->default_val("out");
  app.add_option("--formats", a.formats, "comma-separated: json,npy,bvh,mp4")->default_val("json,npy,bvh,mp4");
  app.add_option("--device", a.p.device, "cpu | cuda | cuda:N")->default_val("cpu");
  app.add_option("--quirk", a.p.quirk_overrides,
                 "override a published-behaviour switch, e.g. --quirk spec_slice_bins_quirk=false (repeatable)");
  app.add_flag("--no-trim", a.no_trim, "keep all 34+30(N-1) frames as the published code returns (default: trim to the audio)");
  app.add_option("--bone-lengths", a.bone_lengths,
                 "published (keypoints from out+mean as given) | rigid (unit directions, table bone lengths)")
      ->default_val("published");
  app.add_option("--width", a.p.width, "video width per panel")->default_val(640);
  app.add_option("--height", a.p.height, "video height")->default_val(480);
  app.add_option("--codec", a.p.codec, "video codec: auto | h264 | mpeg4")->default_val("auto");
  app.add_option("--threads", a.threads, "CPU threads (0 = all cores)")->default_val(0);
  app.add_option("--bvh-skeleton", a.p.bvh_skeleton,
                 "character BVH: gestures.bvh is retargeted onto its hierarchy and rest pose (docs/motion.md)");
  app.add_option("--bvh-map", a.p.bvh_map, "joint map of --bvh-skeleton: beat | zeggs | genea | ha2g | a YAML file (default: detected)");
  app.add_flag("-q,--quiet", a.quiet, "no progress bars");
}

PipelineOptions pipeline_options(const CommonArgs& a, const ResolvedWords& words) {
  use_all_cores(a.threads);
  reuse_freed_memory();
  PipelineOptions p = a.p;
  p.formats = parse_formats(a.formats);
  p.bone_lengths = parse_bone_lengths(a.bone_lengths);
  p.trim_to_audio = !a.no_trim;
  p.progress = !a.quiet;
  p.words_info = words.info();
  for (const auto& w : words.warnings) std::fprintf(stderr, "warning: words: %s\n", w.c_str());
  return p;
}

int report(const PipelineOptions& p, PipelineReport rep, const ResolvedWords& words) {
  if (words.source != "none") rep.written.push_back(write_words_json(p.out_dir, words));
  for (const auto& w : rep.written) std::printf("wrote %s\n", w.c_str());
  std::printf("%s\n", rep.summary.c_str());
  return 0;
}

int finish(const CommonArgs& a, const std::vector<float>& samples, const ResolvedWords& words,
           const nlohmann::json& audio_info) {
  const PipelineOptions p = pipeline_options(a, words);
  return report(p, run_pipeline(samples, words.words, audio_info, p), words);
}

Command generate_cmd(
    "generate",
    {"--audio FILE | --video FILE [--start S] [--duration S] [--audio-stream N] [--words FILE | --transcript TEXT|FILE | --asr on|off] [--model M] [--speaker ID|NAME|random] [--seed N] [--render skeleton|side-by-side] [--out DIR] [--formats json,npy,bvh,mp4]",
     "gestures for speech of any length from any audio or video file (wav, flac, mp3, m4a, ogg, opus, webm, mp4, mkv, mov); words given, aligned or recognized; chunks of 34 frames, stride 30, 4-frame blend",
     "ha2g generate --video talk.mp4 --start 12.5 --duration 30 --render side-by-side --out talk\n"
     "ha2g generate --audio talk.m4a --transcript talk.txt --out out"},
    "Generate gestures for speech of any length: gestures.json/.npy/.bvh/.mp4 (and words.json, the words\n"
    "used) in --out. Words: --words as given, --transcript aligned to the speech, else recognized (--asr off:\n"
    "none).\n"
    "The log-mel of the whole input is computed once; 34-frame windows at a 2 s stride are generated in turn,\n"
    "each seeded by the previous one and cross-faded over 4 frames (DESIGN §8).",
    [](CLI::App& app) {
      auto a = std::make_shared<CommonArgs>();
      auto in = std::make_shared<AudioArgs>();
      auto words = std::make_shared<std::string>();
      auto render = std::make_shared<std::string>("skeleton");
      add_audio_args(app, *in,
                     "speech: any audio or video file FFmpeg reads (wav, flac, mp3, m4a/aac, ogg, opus, webm, mp4, mkv, "
                     "mov), any rate and channels",
                     true, true);
      auto transcript = std::make_shared<std::string>();
      auto asr_mode = std::make_shared<std::string>("on");
      auto asr_args = std::make_shared<AsrArgs>();
      app.add_option("--words", *words,
                     "word timings: Praat TextGrid, JSON or TSV (used as given; times in the file's clock)");
      app.add_option("--transcript", *transcript,
                     "what is said (text, or a text file) without times: aligned to the speech");
      app.add_option("--asr", *asr_mode,
                     "without --words/--transcript: on = recognize the words (pocketsphinx, English), off = no "
                     "words (the text branch sees padding only)")
          ->check(CLI::IsMember({"on", "off"}))
          ->default_val("on");
      add_asr_options(app, *asr_args);
      app.add_option("--render", *render,
                     "what gestures.mp4 shows: skeleton | side-by-side (the source video on the left, the skeleton on "
                     "the right, the source's audio; needs a file with a video stream)")
          ->default_val("skeleton")
          ->check(CLI::IsMember({"skeleton", "side-by-side"}));
      add_common(app, *a);
      return [=]() {
        const media::AudioInput input = audio_input(*in);
        CommonArgs args = *a;
        if (*render == "side-by-side") {
          args.p.side_by_side = {input.path, input.media.stream, input.read.window.start_s};
          args.p.audio_limits = input.read.limits;
          if (args.formats.find("mp4") == std::string::npos) args.formats += ",mp4";
          // A source without a picture fails now, before decoding, recognition and the output folder
          // (run_pipeline checks it too, for its other callers).
          media::VideoReader(input.path, args.p.height);
        }
        WordsRequest wr;
        wr.words_file = *words;
        wr.transcript = *transcript;
        wr.asr = *asr_mode == "on";
        wr.asr_options = asr_options_from(*asr_args, a->threads);
        wr.progress = !a->quiet;
        {
          // Nothing needs the whole signal (recognition and alignment read the file several times): stream
          // it, so memory does not grow with its length (asr::recognize_stream / align_stream,
          // run_pipeline_streamed).
          media::open_audio_input(input);  // a file that cannot be read fails here, before the model loads
          // A file that turns out damaged while it is read (the streams read it as they go) leaves no
          // output folder behind that this run made.
          std::error_code ec;
          const bool had_out = std::filesystem::exists(args.p.out_dir, ec);
          ensure_dir(args.p.out_dir);
          try {
            const std::function<SampleSource()> open = [&input]() -> SampleSource {
              std::shared_ptr<AudioReader> reader = media::open_audio_input(input);
              return [reader](float* d, int64_t n) { return reader->read(d, n); };
            };
            ResolvedWords w = resolve_words_streamed(open, wr);
            if (w.source == "given") w.words = shift_words(w.words, input.read.window.start_s);
            const PipelineOptions p = pipeline_options(args, w);
            return report(p, run_pipeline_streamed(input, w.words, {{"words_file", *words}}, p), w);
          } catch (...) {
            if (!had_out) std::filesystem::remove(args.p.out_dir, ec);  // only when empty
            throw;
          }
        }
      };
    });

Command say_cmd(
    "say",
    {"\"TEXT\" [--voice en-us] [--rate 160] [--out DIR]",
     "text → espeak-ng speech (with word timings) → gestures",
     "ha2g say \"Hello there. I am talking with my hands.\" --out demo"},
    "Speak TEXT with espeak-ng (its word events give the word timings) and generate gestures for it;\n"
    "writes speech.wav besides the outputs of `generate`.",
    [](CLI::App& app) {
      auto a = std::make_shared<CommonArgs>();
      auto text = std::make_shared<std::string>();
      auto so = std::make_shared<SpeechOptions>();
      app.add_option("text", *text, "the text to speak")->required();
      app.add_option("--voice", so->voice, "espeak-ng voice (en-us, en, de, ...)")->default_val("en-us");
      app.add_option("--rate", so->rate_wpm, "speaking rate, words per minute")->default_val(160);
      add_common(app, *a);
      return [=]() {
        SpokenText s = speak_for_pipeline(*text, *so);
        ensure_dir(a->p.out_dir);
        const std::string wav = a->p.out_dir + "/speech.wav";
        write_wav(wav, s.speech.samples, s.speech.sample_rate);
        std::printf("wrote %s (%.1f s, %zu words)\n", wav.c_str(), s.speech.duration_s(), s.words.size());
        return finish(*a, s.speech.samples, known_words(s.speech.words, "tts"), {{"file", wav}, {"text", *text}, {"voice", so->voice}});
      };
    });

}  // namespace
}  // namespace ha2g::cli
