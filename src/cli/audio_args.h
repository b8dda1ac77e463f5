// CLI options for reading speech from any audio or video file, shared by generate, render and
// evaluate-motion: --audio / --video, --audio-stream, --start, --duration and the decoding limits.
#pragma once
#include <CLI/CLI.hpp>

#include <string>

#include "common/error.h"
#include "media/audio_input.h"

namespace ha2g::cli {

struct AudioArgs {
  std::string audio, video;
  int stream = -1;
  double start = 0, duration = -1;
  double max_duration = 4 * 3600.0;
  int max_channels = 16;
  std::string backend = "auto", resampler = "resampy";
  bool float_decode = false;
  CLI::Option* start_opt = nullptr;
  CLI::Option* stream_opt = nullptr;

  const std::string& file() const { return video.empty() ? audio : video; }
};

// `audio_help` describes --audio for this command (nullptr: no --audio, the command takes the file as an
// argument into `a.audio`); `with_video` adds --video; `with_resampler` adds --resampler (commands that
// only play the audio back use soxr and do not offer it).
inline void add_audio_args(CLI::App& app, AudioArgs& a, const char* audio_help, bool with_video, bool with_resampler) {
  CLI::Option* au = audio_help ? app.add_option("--audio", a.audio, audio_help) : nullptr;
  if (with_video) {
    CLI::Option* vi = app.add_option("--video", a.video,
                                     "a video of the talk (mp4, mkv, mov, webm, ...): its speech is used, and "
                                     "--render side-by-side shows it beside the gestures");
    if (au) au->excludes(vi);
  }
  a.stream_opt = app.add_option("--audio-stream", a.stream,
                                "which audio stream of the file, 0-based (default: the one ffmpeg picks)");
  a.start_opt = app.add_option("--start", a.start, "use the speech from this time on (seconds)");
  app.add_option("--duration", a.duration, "use this many seconds of speech (default: to the end)");
  app.add_option("--max-duration", a.max_duration, "refuse audio longer than this (seconds; a guard against bombs)")
      ->default_val(4 * 3600);
  app.add_option("--max-channels", a.max_channels, "refuse audio with more channels")->default_val(16);
  app.add_option("--audio-backend", a.backend,
                 "auto (libsndfile for wav/flac/ogg/aiff as librosa 0.8.1 read them, FFmpeg for the rest) | sndfile | "
                 "ffmpeg")
      ->default_val("auto");
  app.add_flag("--float-decode", a.float_decode,
               "keep FFmpeg's float samples (default: 16-bit like librosa 0.8.1's audioread pipe)");
  if (with_resampler)
    app.add_option("--resampler", a.resampler, "resampy (librosa 0.8.1, default) | resampy-0.4.2 | soxr_hq (fast)")
        ->default_val("resampy");
}

// Checks the arguments and builds the input; `resampler` overrides --resampler when given.
inline media::AudioInput audio_input(const AudioArgs& a, const char* resampler = nullptr) {
  media::AudioInput in;
  in.path = a.file();
  require(!in.path.empty(), "--audio", "no speech file given (--audio FILE or --video FILE)");
  require(a.stream >= -1, "--audio-stream", "must be 0 or more");
  require(a.start >= 0, "--start", "must be 0 or more seconds");
  require(a.duration == -1 || a.duration > 0, "--duration", "must be more than 0 seconds");
  require(a.max_duration > 0, "--max-duration", "must be more than 0 seconds");
  require(a.max_channels >= 1 && a.max_channels <= 1024, "--max-channels", "must be between 1 and 1024");
  in.media.stream = a.stream;
  in.media.backend = media::parse_audio_backend(a.backend);
  in.media.pcm16 = !a.float_decode;
  in.read.window.start_s = a.start;
  in.read.window.duration_s = a.duration;
  in.read.limits.max_seconds = a.max_duration;
  in.read.limits.max_channels = a.max_channels;
  in.read.resampler = parse_resampler(resampler ? resampler : a.resampler, "--resampler");
  return in;
}

}  // namespace ha2g::cli
