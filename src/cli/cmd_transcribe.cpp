// `ha2g transcribe`: words with start/end times from speech: recognition, or alignment of a transcript.
#include <cstdio>
#include <memory>

#include "asr/transcribe.h"
#include "audio/audio.h"
#include "cli/asr_args.h"
#include "cli/audio_args.h"
#include "cli/command.h"
#include "common/progress.h"
#include "text/words.h"

namespace ha2g::cli {
namespace {

struct TranscribeArgs {
  std::string transcript, out, format = "auto";
  AudioArgs in;
  AsrArgs asr;
  int threads = 0;
  bool quiet = false;
};

WordFormat parse_format(const std::string& f) {
  if (f == "json") return WordFormat::kJson;
  if (f == "tsv") return WordFormat::kTsv;
  if (f == "textgrid" || f == "TextGrid") return WordFormat::kTextGrid;
  return WordFormat::kAuto;
}

const std::string kHelp =
    "Words with start/end times from speech (English; pocketsphinx with Debian's en-us models, offline).\n"
    "Without --transcript the speech is recognized; with it the transcript's words are aligned to the speech\n"
    "(every word gets a time; words the aligner cannot place are interpolated and flagged \"interpolated\").\n"
    "Writes JSON, TSV or a Praat TextGrid (by --out's extension); without --out the words go to stdout as TSV.\n"
    "Times are the file's (with --start, counted from the file's start).\n"
    "Settings (--asr-set key=value, or a YAML file for --asr-config):\n" +
    asr::asr_options_help();

Command cmd("transcribe",
            {"FILE [--transcript TEXT|FILE] [--start S] [--duration S] [--audio-stream N] [--out words.json|.tsv|.TextGrid]",
             "words with start/end times from speech in any audio or video file: recognized, or a transcript aligned",
             "ha2g transcribe talk.m4a --out talk.words.json\n"
             "ha2g transcribe talk.mp4 --transcript talk.txt --out talk.TextGrid"},
            kHelp.c_str(), [](CLI::App& app) {
  auto a = std::make_shared<TranscribeArgs>();
  app.add_option("audio", a->in.audio,
                 "speech: any audio or video file FFmpeg reads (wav, flac, mp3, m4a/aac, ogg, opus, webm, mp4, mkv, "
                 "mov), any rate and channels")
      ->required();
  add_audio_args(app, a->in, nullptr, false, true);
  app.add_option("--transcript", a->transcript, "what is said: the text itself, or a text file");
  app.add_option("--out", a->out, "words.json | words.tsv | words.TextGrid (default: TSV on stdout)");
  app.add_option("--format", a->format, "auto (by --out's extension) | json | tsv | textgrid")
      ->check(CLI::IsMember({"auto", "json", "tsv", "textgrid", "TextGrid"}))
      ->default_val("auto");
  app.add_option("--threads", a->threads, "decoders in parallel (0 = all cores, at most 4)")->default_val(0);
  app.add_flag("-q,--quiet", a->quiet, "no progress bars");
  add_asr_options(app, a->asr);
  return [a]() {
    const asr::AsrOptions o = asr_options_from(a->asr, a->threads);
    // Read the transcript before the audio: a missing file is reported without decoding anything.
    const std::string text = a->transcript.empty() ? "" : asr::read_transcript(a->transcript);
    const media::AudioInput input = audio_input(a->in);
    const std::vector<float> samples = media::load_audio_input(input);
    const bool progress = !a->quiet && !a->out.empty();
    const asr::Transcript t = a->transcript.empty() ? asr::recognize(samples, o, progress)
                                                    : asr::align(samples, asr::transcript_tokens(text), o, progress);
    for (const auto& w : t.warnings) std::fprintf(stderr, "warning: %s: %s\n", input.path.c_str(), w.c_str());

    std::vector<Word> words;
    for (const auto& w : t.words) words.push_back({w.word, w.start, w.end});
    words = shift_words(words, -input.read.window.start_s);  // the speech used starts at --start
    WordWriteOptions wo;
    wo.format = parse_format(a->format);
    wo.extra = t.extras();
    wo.meta = t.info();
    wo.meta["audio"] = input.path;
    wo.duration = t.audio_seconds;
    if (a->out.empty()) {
      if (wo.format == WordFormat::kAuto) wo.format = WordFormat::kTsv;
      std::fputs(format_words(words, wo).c_str(), stdout);
    } else {
      write_words(a->out, words, wo);
    }
    const char* what = t.source == "asr" ? "recognized" : "aligned";
    std::fprintf(a->out.empty() ? stderr : stdout, "%s%s %zu words%s in %.1f s of audio in %s (%.1fx real time)\n",
                 a->out.empty() ? "" : ("wrote " + a->out + ": ").c_str(), what, t.words.size(),
                 t.source == "aligned" ? (" (" + std::to_string(t.n_interpolated) + " interpolated)").c_str() : "",
                 t.audio_seconds, format_duration(t.compute_seconds).c_str(),
                 t.audio_seconds / std::max(t.compute_seconds, 1e-9));
    return 0;
  };
});

}  // namespace
}  // namespace ha2g::cli
