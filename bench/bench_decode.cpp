// Benchmark: audio decoding speed of libsndfile and FFmpeg on the same files (WAV int16/float, FLAC, OGG
// Vorbis), FFmpeg alone on the lossy formats (m4a/AAC, mp3, Opus), and the resamplers one-shot vs streamed
// — the numbers behind the backend choice in src/media/README.md. The files are made first (not timed).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <unistd.h>

#include "../tests/media_maker.h"
#include "audio/audio.h"
#include "common/error.h"
#include "media/audio_input.h"

using namespace ha2g;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// Speech-like test signal: a voiced tone with a syllable envelope plus noise.
std::vector<float> signal(int rate, int channels, double seconds) {
  std::mt19937 rng(1);
  std::normal_distribution<float> nd(0.f, 0.02f);
  std::vector<float> x(size_t(rate * seconds) * size_t(channels));
  for (size_t i = 0; i < x.size() / size_t(channels); ++i) {
    const double t = double(i) / rate;
    const float v = float(0.3 * std::sin(2 * M_PI * 180 * t) * (0.5 + 0.5 * std::sin(2 * M_PI * 3 * t))) + nd(rng);
    for (int c = 0; c < channels; ++c) x[i * size_t(channels) + size_t(c)] = v;
  }
  return x;
}

// Seconds to decode every native frame (best of `reps`).
double decode_time(const std::string& path, media::AudioBackend b, bool pcm16, int reps, int64_t* frames) {
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    media::MediaAudioOptions o;
    o.backend = b;
    o.pcm16 = pcm16;
    const double t0 = now();
    NativeReader rd(media::open_media_audio(path, o));
    std::vector<float> buf(size_t(65536) * size_t(rd.channels()));
    int64_t n = 0;
    while (int64_t k = rd.read(buf.data(), 65536)) n += k;
    best = std::min(best, now() - t0);
    *frames = n;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 120;
  int rate = 44100, channels = 2, reps = 3;
  CLI::App app{"Decoding speed of libsndfile vs FFmpeg on the same files, FFmpeg on lossy formats, and the\n"
               "resamplers one-shot vs streamed (x real time, best of --reps)."};
  app.add_option("--seconds", seconds, "length of the test files")->capture_default_str()->check(CLI::Range(1.0, 7200.0));
  app.add_option("--rate", rate, "their sample rate")->capture_default_str()->check(CLI::Range(8000, 192000));
  app.add_option("--channels", channels, "their channel count")->capture_default_str()->check(CLI::Range(1, 8));
  app.add_option("--reps", reps, "repetitions (the best counts)")->capture_default_str()->check(CLI::Range(1, 100));
  app.footer("\nExample:\n  build/bench/bench_decode --seconds 120 --reps 3");
  CLI11_PARSE(app, argc, argv);
  try {
    const std::string dir = std::filesystem::temp_directory_path() / ("ha2g_bench_decode_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::vector<float> x = signal(rate, channels, seconds);
    write_wav(dir + "/s16.wav", x.data(), int64_t(x.size()) / channels, rate, channels, WavEncoding::kPcm16);
    write_wav(dir + "/f32.wav", x.data(), int64_t(x.size()) / channels, rate, channels, WavEncoding::kFloat32);
    struct Lossy {
      const char* file;
      const char* format;
      const char* encoder;
    };
    const Lossy lossy[] = {{"a.flac", "flac", "flac"},      {"a.ogg", "ogg", "libvorbis"}, {"a.m4a", "ipod", "aac"},
                           {"a.mp3", "mp3", "libmp3lame"}, {"a.webm", "webm", "libopus"}};
    for (const Lossy& l : lossy) {
      test::AudioTrack t;
      t.encoder = l.encoder;
      t.samples = x;
      t.sample_rate = rate;
      t.channels = channels;
      t.bit_rate = 128000;
      test::write_media(dir + "/" + l.file, l.format, {t});
    }
    std::printf("bench_decode: %.0f s, %d Hz, %d ch; decode only (native rate), x real time (best of %d)\n", seconds, rate,
                channels, reps);
    std::printf("  %-8s %12s %12s %12s\n", "file", "libsndfile", "ffmpeg", "ffmpeg f32");
    for (const char* f : {"s16.wav", "f32.wav", "a.flac", "a.ogg", "a.m4a", "a.mp3", "a.webm"}) {
      const std::string p = dir + "/" + f;
      int64_t n = 0;
      std::string sf = "-";
      if (try_open_sndfile(p, SndfileFormats::kSoundfile2021)) {
        char b[32];
        std::snprintf(b, sizeof b, "%.0fx", seconds / decode_time(p, media::AudioBackend::kSndfile, true, reps, &n));
        sf = b;
      }
      const double ff = decode_time(p, media::AudioBackend::kFfmpeg, true, reps, &n);
      const double ff32 = decode_time(p, media::AudioBackend::kFfmpeg, false, reps, &n);
      std::printf("  %-8s %12s %11.0fx %11.0fx\n", f, sf.c_str(), seconds / ff, seconds / ff32);
    }
    // Resampling to 16 kHz mono, one-shot vs streamed in 64 Ki-frame blocks (the reader's block size).
    const Audio a = load_audio(dir + "/s16.wav");
    const std::vector<float> mono = downmix_mean(a);
    std::printf("  resample %d -> 16000 Hz: %12s %12s\n", rate, "one-shot", "streamed");
    for (Resampler r : {Resampler::kResampy022, Resampler::kResampy042, Resampler::kSoxrHQ}) {
      double t0 = now();
      std::vector<float> one = resample(mono, rate, 16000, r);
      const double t_one = now() - t0;
      t0 = now();
      StreamResampler s(rate, 16000, r);
      std::vector<float> out;
      for (size_t i = 0; i < mono.size(); i += 65536)
        s.push(mono.data() + i, int64_t(std::min<size_t>(65536, mono.size() - i)), out);
      s.finish(out);
      const double t_stream = now() - t0;
      std::printf("    %-22s %11.0fx %11.0fx  %s\n", resampler_name(r).c_str(), seconds / t_one, seconds / t_stream,
                  out == one ? "identical" : "DIFFERENT");
    }
    std::filesystem::remove_all(dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
