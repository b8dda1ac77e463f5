// Tests of media input: speech from audio and video containers (files made at test time with the FFmpeg
// libraries) against the WAV they came from, stream choice, windows, bad files, resource limits
// (compressed bombs, huge samples, channel counts), the streaming resampler, and the side-by-side render.
#include <fcntl.h>
#include <sndfile.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "audio/audio.h"
#include "common/error.h"
#include "media/audio_input.h"
#include "media/container.h"
#include "media/video_input.h"
#include "media_maker.h"
#include "render/side_by_side.h"
#include "skeleton/skeleton.h"
#include "text/tts.h"
#include "testing.h"

using namespace ha2g;
namespace fs = std::filesystem;

namespace {

// Three seconds of espeak-ng speech at `rate` Hz, duplicated into `channels` (the right channel quieter).
std::vector<float> speech(int rate, int channels = 1) {
  static const Speech s = speak("Hello there. I am talking with my hands, and every word gets a gesture.", {}, 44100);
  std::vector<float> mono = rate == 44100 ? s.samples : resample(s.samples, 44100, rate, Resampler::kSoxrHQ);
  std::vector<float> x(mono.size() * size_t(channels));
  for (size_t i = 0; i < mono.size(); ++i)
    for (int c = 0; c < channels; ++c) x[i * size_t(channels) + size_t(c)] = mono[i] * (c == 0 ? 1.0f : 0.6f);
  return x;
}

std::vector<float> tone(double hz, int rate, double seconds, double amp = 0.4) {
  std::vector<float> x(size_t(seconds * rate));
  for (size_t i = 0; i < x.size(); ++i) x[i] = float(amp * std::sin(2 * M_PI * hz * double(i) / rate));
  return x;
}

void write_wav_file(const std::string& path, const std::vector<float>& x, int rate, int channels,
                    WavEncoding e = WavEncoding::kPcm16) {
  write_wav(path, x.data(), int64_t(x.size()) / channels, rate, channels, e);
}

void write_bytes(const std::string& path, const std::string& b) {
  std::ofstream o(path, std::ios::binary);
  o.write(b.data(), std::streamsize(b.size()));
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<float> load16k(const std::string& path, int stream = -1, bool pcm16 = true,
                           media::AudioBackend b = media::AudioBackend::kAuto, AudioWindow w = {}) {
  media::AudioInput in;
  in.path = path;
  in.media.stream = stream;
  in.media.pcm16 = pcm16;
  in.media.backend = b;
  in.read.window = w;
  return media::load_audio_input(in);
}

// Log-mel (dB) distance of two 16 kHz signals, over the time-frequency cells where the reference has
// energy (within 50 dB of its maximum): codecs change the near-silent cells most, the model sees all.
struct MelDistance {
  double mean_abs_db = 0, p95_abs_db = 0;
  int64_t frames_a = 0, frames_b = 0;
};
MelDistance mel_distance(const std::vector<float>& ref, const std::vector<float>& got) {
  torch::Tensor a = log_mel_db(ref), b = log_mel_db(got);
  MelDistance d;
  d.frames_a = a.size(1);
  d.frames_b = b.size(1);
  const int64_t T = std::min(a.size(1), b.size(1));
  a = a.slice(1, 0, T);
  b = b.slice(1, 0, T);
  torch::Tensor mask = a > -50;
  torch::Tensor diff = (a - b).abs().masked_select(mask);
  d.mean_abs_db = diff.mean().item<double>();
  d.p95_abs_db = diff.quantile(0.95).item<double>();
  return d;
}

// The dominant of two test frequencies in a signal (by correlation).
double power_at(const std::vector<float>& x, double hz, int rate) {
  double re = 0, im = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    re += x[i] * std::cos(2 * M_PI * hz * double(i) / rate);
    im += x[i] * std::sin(2 * M_PI * hz * double(i) / rate);
  }
  return (re * re + im * im) / double(x.size());
}

void expect_one_line_error(const std::function<void()>& f, const std::string& where, const std::string& needle = "") {
  try {
    f();
    ADD_FAILURE() << "no error for " << where;
  } catch (const Error& e) {
    EXPECT_EQ(e.where(), where) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    if (!needle.empty()) EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

std::string exe() { return test::binary_dir() + "/ha2g"; }
std::string default_model() { return test::source_dir() + "/models/ha2g_default.safetensors"; }

}  // namespace

// Every container and codec of the issue decodes to the speech of the WAV it was made from, within the
// codec's loss, measured on the log-mel the model sees.
TEST(MediaDecode, ContainersMatchTheirWavInLogMel) {
  const std::string dir = test::temp_dir("media_containers");
  const std::vector<float> x = speech(44100, 2);
  write_wav_file(dir + "/ref.wav", x, 44100, 2);
  const std::vector<float> ref = load16k(dir + "/ref.wav");
  ASSERT_GT(ref.size(), 16000u * 2);
  test::VideoTrack v;
  v.frames = 25 * 5;
  struct Case {
    std::string file, format, encoder;
    bool video;
    double max_mean_db;
  };
  const std::vector<Case> cases = {
      {"a.m4a", "ipod", "aac", false, 1.5},          {"a.mp3", "mp3", "libmp3lame", false, 1.5},
      {"a.webm", "webm", "libopus", false, 1.5},     {"a.ogg", "ogg", "libvorbis", false, 1.5},
      {"a.flac", "flac", "flac", false, 0.05},       {"a.mkv", "matroska", "libopus", true, 1.5},
      {"a.mov", "mov", "aac", true, 1.5},            {"a.mp4", "mp4", "aac", true, 1.5},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    if (!avcodec_find_encoder_by_name(c.encoder.c_str())) {
      std::printf("[ media ] %s: this FFmpeg has no %s encoder, not tested\n", c.file.c_str(), c.encoder.c_str());
      continue;
    }
    test::AudioTrack t;
    t.encoder = c.encoder;
    t.samples = x;
    t.sample_rate = 44100;
    t.channels = 2;
    t.bit_rate = 128000;
    test::write_media(dir + "/" + c.file, c.format, {t}, c.video ? &v : nullptr);
    AudioStreamInfo info;
    media::AudioInput in;
    in.path = dir + "/" + c.file;
    const std::vector<float> got = media::load_audio_input(in, &info);
    EXPECT_EQ(info.channels, 2);
    MelDistance d = mel_distance(ref, got);
    EXPECT_NEAR(double(got.size()), double(ref.size()), 0.1 * 16000) << "codec padding should be trimmed";
    EXPECT_LT(d.mean_abs_db, c.max_mean_db) << "p95 " << d.p95_abs_db;
    std::printf("[ media ] %-7s %-10s backend %-10s: mean |dB| %.3f, p95 %.3f, %lld vs %lld frames\n", c.file.c_str(),
                info.codec.c_str(), info.backend.c_str(), d.mean_abs_db, d.p95_abs_db, (long long)d.frames_b,
                (long long)d.frames_a);
  }
}

// Where both backends read a file, they give the same samples (the basis of keeping libsndfile).
TEST(MediaDecode, LibsndfileAndFfmpegAgreeOnLosslessFiles) {
  const std::string dir = test::temp_dir("media_backends");
  const std::vector<float> x = speech(22050, 2);
  write_wav_file(dir + "/s16.wav", x, 22050, 2, WavEncoding::kPcm16);
  write_wav_file(dir + "/f32.wav", x, 22050, 2, WavEncoding::kFloat32);
  test::AudioTrack t;
  t.encoder = "flac";
  t.samples = x;
  t.sample_rate = 22050;
  t.channels = 2;
  test::write_media(dir + "/a.flac", "flac", {t});
  for (const char* f : {"s16.wav", "f32.wav", "a.flac"}) {
    SCOPED_TRACE(f);
    const std::string p = dir + "/" + f;
    const bool is_float = std::string(f) == "f32.wav";
    std::vector<float> a = load16k(p, -1, !is_float, media::AudioBackend::kSndfile);
    std::vector<float> b = load16k(p, -1, !is_float, media::AudioBackend::kFfmpeg);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a, b);
    auto auto_info = media::open_media_audio(p)->info();
    EXPECT_EQ(auto_info.backend, "libsndfile");
  }
  // Float samples through the 16-bit path are rounded like librosa 0.8.1's audioread pipe (ffmpeg -f s16le).
  media::MediaAudioOptions mo;
  mo.pcm16 = true;
  NativeReader q(media::open_ffmpeg_audio(dir + "/f32.wav", mo));
  std::vector<float> buf(size_t(2 * x.size()));
  const int64_t n = q.read(buf.data(), int64_t(x.size()) / 2);
  ASSERT_EQ(n, int64_t(x.size()) / 2);
  for (size_t i = 0; i < x.size(); ++i)
    ASSERT_EQ(buf[i], float(std::clamp(std::lrintf(x[i] * 32768.0f), -32768L, 32767L)) / 32768.0f) << i;
}

TEST(MediaDecode, AudioStreamChoiceAndListing) {
  const std::string dir = test::temp_dir("media_streams");
  test::AudioTrack a, b;
  a.samples = tone(300, 16000, 2.0);
  a.language = "eng";
  b.samples = tone(1000, 16000, 2.0);
  b.language = "deu";
  test::VideoTrack v;
  v.frames = 50;
  test::write_media(dir + "/two.mkv", "matroska", {a, b}, &v);
  // The default: the stream ffmpeg maps (the default-marked first track).
  AudioStreamInfo info;
  media::AudioInput in;
  in.path = dir + "/two.mkv";
  std::vector<float> d = media::load_audio_input(in, &info);
  EXPECT_EQ(info.n_audio_streams, 2);
  EXPECT_EQ(info.stream, 0);
  EXPECT_GT(power_at(d, 300, 16000), 10 * power_at(d, 1000, 16000));
  std::vector<float> s1 = load16k(dir + "/two.mkv", 1);
  EXPECT_GT(power_at(s1, 1000, 16000), 10 * power_at(s1, 300, 16000));
  expect_one_line_error([&] { load16k(dir + "/two.mkv", 2); }, dir + "/two.mkv", "--audio-stream 2 does not exist");
  expect_one_line_error([&] { load16k(dir + "/two.mkv", 1, true, media::AudioBackend::kSndfile); }, dir + "/two.mkv");
}

TEST(MediaDecode, WindowsFollowLibrosaOffsetAndDuration) {
  const std::string dir = test::temp_dir("media_window");
  const std::vector<float> x = speech(22050);
  write_wav_file(dir + "/a.wav", x, 22050, 1);
  // soundfile path: int(offset · sr) native frames, then resampled.
  const Audio whole = load_audio(dir + "/a.wav");
  const int64_t s0 = int64_t(0.7 * 22050), n = int64_t(1.3 * 22050);
  std::vector<float> want(whole.samples.begin() + s0, whole.samples.begin() + s0 + n);
  want = resample(want, 22050, 16000);
  EXPECT_EQ(load16k(dir + "/a.wav", -1, true, media::AudioBackend::kAuto, {0.7, 1.3}), want);
  // The same in a FLAC, where the start is a seek into compressed frames: still the exact frames.
  {
    SF_INFO info{};
    info.samplerate = 22050;
    info.channels = 1;
    info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_16;
    SNDFILE* f = sf_open((dir + "/a.flac").c_str(), SFM_WRITE, &info);
    ASSERT_NE(f, nullptr) << sf_strerror(nullptr);
    sf_writef_float(f, x.data(), sf_count_t(x.size()));
    sf_close(f);
  }
  const Audio flac = load_audio(dir + "/a.flac");
  std::vector<float> want_flac(flac.samples.begin() + s0, flac.samples.begin() + s0 + n);
  EXPECT_EQ(load16k(dir + "/a.flac", -1, true, media::AudioBackend::kAuto, {0.7, 1.3}),
            resample(want_flac, 22050, 16000));
  // audioread path (FFmpeg): int(np.round(offset · sr)).
  test::AudioTrack t;
  t.samples = x;
  t.sample_rate = 22050;
  t.encoder = "pcm_s16le";
  test::write_media(dir + "/a.mkv", "matroska", {t});
  std::vector<float> full_native;
  {
    auto dec = media::open_ffmpeg_audio(dir + "/a.mkv");
    NativeReader r(std::move(dec));
    std::vector<float> buf(4096);
    while (int64_t k = r.read(buf.data(), 4096)) full_native.insert(full_native.end(), buf.begin(), buf.begin() + k);
  }
  const int64_t r0 = int64_t(std::nearbyint(0.7 * 22050)), rn = int64_t(std::nearbyint(1.3 * 22050));
  std::vector<float> want2(full_native.begin() + r0, full_native.begin() + r0 + rn);
  EXPECT_EQ(load16k(dir + "/a.mkv", -1, true, media::AudioBackend::kAuto, {0.7, 1.3}), resample(want2, 22050, 16000));
  // A start past the end is an error, not empty audio.
  expect_one_line_error([&] { load16k(dir + "/a.wav", -1, true, media::AudioBackend::kAuto, {60, -1}); },
                        dir + "/a.wav", "past the end");
}

TEST(MediaDecode, BadFilesAreOneLineErrors) {
  const std::string dir = test::temp_dir("media_bad");
  test::AudioTrack t;
  t.samples = speech(16000);
  test::VideoTrack v;
  v.frames = 75;
  test::write_media(dir + "/good.mp4", "mp4", {t}, &v);
  test::write_media(dir + "/fast.mp4", "mp4", {t}, &v, true);
  test::write_media(dir + "/video_only.mp4", "mp4", {}, &v);
  const std::string good = read_bytes(dir + "/good.mp4"), fast = read_bytes(dir + "/fast.mp4");
  write_bytes(dir + "/truncated.mp4", good.substr(0, good.size() / 2));          // moov at the end: lost
  write_bytes(dir + "/truncated_fast.mp4", fast.substr(0, fast.size() * 6 / 10));  // index intact, data cut
  write_bytes(dir + "/empty.mp4", "");
  write_bytes(dir + "/text.mp4", "This is a text file that someone named .mp4, not a video.\n");
  fs::create_directories(dir + "/folder.mp4");
  EXPECT_NO_THROW(load16k(dir + "/good.mp4"));
  expect_one_line_error([&] { load16k(dir + "/truncated.mp4"); }, dir + "/truncated.mp4");
  expect_one_line_error([&] { load16k(dir + "/truncated_fast.mp4"); }, dir + "/truncated_fast.mp4", "truncated");
  expect_one_line_error([&] { load16k(dir + "/video_only.mp4"); }, dir + "/video_only.mp4", "no audio stream");
  expect_one_line_error([&] { load16k(dir + "/empty.mp4"); }, dir + "/empty.mp4", "empty");
  expect_one_line_error([&] { load16k(dir + "/text.mp4"); }, dir + "/text.mp4", "not a media file");
  expect_one_line_error([&] { load16k(dir + "/missing.mp4"); }, dir + "/missing.mp4", "no such file");
  expect_one_line_error([&] { load16k(dir + "/folder.mp4"); }, dir + "/folder.mp4", "directory");
  expect_one_line_error([&] { media::VideoReader(dir + "/good.mp4", 0); }, dir + "/good.mp4");
  expect_one_line_error([&] { media::VideoReader(dir + "/text.mp4", 120); }, dir + "/text.mp4");
  test::AudioTrack only;
  only.samples = t.samples;
  test::write_media(dir + "/audio_only.m4a", "ipod", {only});
  expect_one_line_error([&] { media::VideoReader(dir + "/audio_only.m4a", 120); }, dir + "/audio_only.m4a",
                        "no video stream");

  // Through the CLI: one line on stderr, a non-zero exit, and no output folder.
  if (!fs::exists(exe())) GTEST_SKIP() << "ha2g not built";
  for (const char* f : {"truncated.mp4", "truncated_fast.mp4", "video_only.mp4", "empty.mp4", "text.mp4"}) {
    SCOPED_TRACE(f);
    std::string out;
    const std::string o = dir + "/out_" + f;
    int rc = test::run(exe() + " generate -q --video " + dir + "/" + f + " --out " + o, &out);
    EXPECT_NE(rc, 0);
    EXPECT_EQ(out.rfind("error: " + dir + "/" + f + ": ", 0), 0u) << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_FALSE(fs::exists(o));
  }
  // Side by side needs a picture: an audio-only file is refused before any work or output.
  std::string out;
  EXPECT_NE(test::run(exe() + " generate -q --model " + default_model() + " --audio " + dir +
                          "/audio_only.m4a --render side-by-side --out " + dir + "/out_sbs",
                      &out),
            0);
  EXPECT_EQ(out.rfind("error: " + dir + "/audio_only.m4a: no video stream", 0), 0u) << out;
  EXPECT_FALSE(fs::exists(dir + "/out_sbs"));
}

// issue #14 item 6: a 10-hour FLAC of silence (a few hundred KB) is refused at once, from its header,
// with bounded memory; one that hides its length is stopped at the limit while decoding.
TEST(AudioLimits, CompressedBombsAreRefusedQuickly) {
  const std::string dir = test::temp_dir("media_bomb");
  const std::string bomb = dir + "/bomb.flac";
  {
    SF_INFO info{};
    info.samplerate = 2000;  // any rate: the limit is on duration (a low one keeps the encoding quick)
    info.channels = 1;
    info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_16;
    SNDFILE* f = sf_open(bomb.c_str(), SFM_WRITE, &info);
    ASSERT_NE(f, nullptr) << sf_strerror(nullptr);
    std::vector<short> zeros(1 << 20, 0);
    const int64_t total = int64_t(10) * 3600 * info.samplerate;
    for (int64_t done = 0; done < total; done += int64_t(zeros.size()))
      sf_writef_short(f, zeros.data(), std::min<int64_t>(int64_t(zeros.size()), total - done));
    sf_close(f);
  }
  const auto size = fs::file_size(bomb);
  EXPECT_LT(size, 8u << 20);
  auto t0 = std::chrono::steady_clock::now();
  expect_one_line_error([&] { load16k(bomb); }, bomb, "limit");
  expect_one_line_error([&] { load_audio(bomb); }, bomb, "limit");
  expect_one_line_error([&] { media::open_ffmpeg_audio(bomb); }, bomb, "limit");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  // The same file with the length in STREAMINFO zeroed ("unknown"): decoded until the limit, then refused.
  std::string b = read_bytes(bomb);
  ASSERT_EQ(b.substr(0, 4), "fLaC");
  // STREAMINFO body starts at byte 8; total samples are the low 36 bits of bytes 21..25 (of the file).
  b[21] = char(b[21] & 0xF0);
  for (int i = 22; i < 26; ++i) b[size_t(i)] = 0;
  write_bytes(dir + "/hidden.flac", b);
  media::AudioInput in;
  in.path = dir + "/hidden.flac";
  in.read.limits.max_seconds = 120;
  t0 = std::chrono::steady_clock::now();
  expect_one_line_error([&] { media::load_audio_input(in); }, in.path, "limit");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);

  // The CLI: refused in well under a second of work, with little memory (measured in a child process).
  if (!fs::exists(exe())) GTEST_SKIP() << "ha2g not built";
  t0 = std::chrono::steady_clock::now();
  pid_t pid = fork();
  if (pid == 0) {
    int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    execl(exe().c_str(), "ha2g", "generate", "-q", "--audio", bomb.c_str(), "--out", (dir + "/out").c_str(), nullptr);
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  ASSERT_EQ(wait4(pid, &status, 0, &ru), pid);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status;
  EXPECT_LT(secs, 20.0);                    // process start with LibTorch included (loaded machine)
  EXPECT_LT(ru.ru_maxrss / 1024, 600);      // MB; the whole CLI process, LibTorch loaded
  std::printf("[ media ] 10 h FLAC bomb (%zu bytes): refused in %.2f s, peak RSS %ld MB\n", size_t(size), secs,
              ru.ru_maxrss / 1024);
  EXPECT_FALSE(fs::exists(dir + "/out"));
}

TEST(AudioLimits, HugeSamplesAndChannelCountsAreRefused) {
  const std::string dir = test::temp_dir("media_limits");
  std::vector<float> x = tone(440, 16000, 0.5);
  x[4000] = 1e20f;  // finite, but its power spectrum overflows float32
  write_wav_file(dir + "/huge.wav", x, 16000, 1, WavEncoding::kFloat32);
  expect_one_line_error([&] { load_audio_16k(dir + "/huge.wav"); }, dir + "/huge.wav", "out of range");
  x[4000] = 3e4f;  // a float WAV in int16 units is odd but its features are the same: accepted
  write_wav_file(dir + "/loud.wav", x, 16000, 1, WavEncoding::kFloat32);
  EXPECT_NO_THROW(load_audio_16k(dir + "/loud.wav"));
  x[4000] = std::nanf("");
  write_wav_file(dir + "/nan.wav", x, 16000, 1, WavEncoding::kFloat32);
  expect_one_line_error([&] { load_audio_16k(dir + "/nan.wav"); }, dir + "/nan.wav", "NaN");
  // 20 channels: refused from the header, before any decoding.
  std::vector<float> many(size_t(20 * 1600), 0.1f);
  write_wav_file(dir + "/many.wav", many, 16000, 20);
  expect_one_line_error([&] { load_audio_16k(dir + "/many.wav"); }, dir + "/many.wav", "20 audio channels");
  expect_one_line_error([&] { media::open_ffmpeg_audio(dir + "/many.wav"); }, dir + "/many.wav", "20 audio channels");
  AudioLimits lim;
  lim.max_channels = 32;
  EXPECT_NO_THROW(load_audio(dir + "/many.wav", lim));
}

// The streaming resampler is the one-shot resampler: bit-identical output for any split into blocks.
TEST(StreamResampler, AnyBlockSplitIsBitIdentical) {
  std::mt19937 rng(3);
  std::normal_distribution<float> nd(0, 0.2f);
  for (int sr : {44100, 48000, 22050, 8000, 11025}) {
    std::vector<float> x(size_t(sr) * 3 / 2 + 77);
    for (float& v : x) v = nd(rng);
    for (Resampler r : {Resampler::kResampy022, Resampler::kResampy042, Resampler::kSoxrHQ}) {
      SCOPED_TRACE(std::to_string(sr) + " " + resampler_name(r));
      const std::vector<float> one = resample(x, sr, 16000, r);
      EXPECT_EQ(int64_t(one.size()), int64_t(std::ceil(double(x.size()) * 16000.0 / sr)));
      StreamResampler s(sr, 16000, r);
      std::vector<float> got;
      std::uniform_int_distribution<int64_t> block(1, 30000);
      for (size_t i = 0; i < x.size();) {
        const int64_t n = std::min<int64_t>(block(rng), int64_t(x.size() - i));
        s.push(x.data() + i, n, got);
        i += size_t(n);
      }
      s.finish(got);
      ASSERT_EQ(got.size(), one.size());
      EXPECT_EQ(got, one);
    }
  }
}

// The block reader equals decoding everything, downmixing and resampling in one go.
TEST(AudioReader, EqualsTheWholeFilePath) {
  const std::string dir = test::temp_dir("media_reader");
  const std::vector<float> x = speech(44100, 2);
  write_wav_file(dir + "/st.wav", x, 44100, 2);
  const Audio a = load_audio(dir + "/st.wav");
  const std::vector<float> want = resample(downmix_mean(a), 44100, 16000);
  AudioReader r(open_sndfile(dir + "/st.wav"));
  std::vector<float> got, buf(777);
  while (int64_t k = r.read(buf.data(), int64_t(buf.size()))) got.insert(got.end(), buf.begin(), buf.begin() + k);
  EXPECT_EQ(got, want);
  EXPECT_EQ(load_audio_16k(dir + "/st.wav"), want);
}

// A source video whose colour changes every second: the left panel at output time t must show the
// source at start + t, the right panel the skeleton, with the source's audio.
TEST(SideBySide, SourceVideoBesideTheSkeletonOnOneClock) {
  const std::string dir = test::temp_dir("media_sbs");
  const uint32_t colours[] = {0xff0000, 0x00ff00, 0x0000ff, 0xffff00, 0x00ffff, 0xff00ff};
  test::VideoTrack v;
  v.width = 192;
  v.height = 108;
  v.fps = 25;
  v.frames = 25 * 6;
  v.colour = [&](int64_t k) { return colours[size_t(k / 25) % 6]; };
  test::AudioTrack t;
  t.samples = tone(440, 16000, 6.0);
  test::write_media(dir + "/src.mp4", "mp4", {t}, &v);
  const Skeleton& sk = ted_expressive();
  Motion m = motion_from_normalized(torch::zeros({30, sk.pose_dim()}), sk);  // 2 s at 15 fps
  SideBySideOptions o;
  o.height = 120;
  o.skeleton_width = 160;
  o.progress = false;
  SideBySideReport r = render_side_by_side(dir + "/out.mp4", m, {dir + "/src.mp4", -1, 1.5}, o);
  EXPECT_EQ(r.frames, 50);
  EXPECT_NEAR(r.fps, 25, 1e-9);
  EXPECT_EQ(r.video_width, 212);  // 192:108 at 120 rows: 213.3, even
  EXPECT_EQ(r.width, 212 + 160);
  EXPECT_TRUE(r.audio);
  auto c = media::Container::open(dir + "/out.mp4");
  EXPECT_EQ(c->audio_streams().size(), 1u);
  EXPECT_NEAR(c->declared_duration_s(c->video_streams()[0]), 2.0, 0.1);
  media::VideoReader back(dir + "/out.mp4", 120);
  ASSERT_EQ(back.info().out_width, r.width);
  for (double tt : {0.2, 0.7, 1.2, 1.8}) {
    SCOPED_TRACE(tt);
    const uint32_t* px = back.frame_at(tt);
    const uint32_t want = colours[size_t(std::floor(1.5 + tt)) % 6];
    const uint32_t got = px[60 * size_t(r.width) + 100];
    for (int sh : {0, 8, 16}) EXPECT_NEAR(double((got >> sh) & 0xff), double((want >> sh) & 0xff), 40.0);
    // The skeleton panel has its dark background, not the video.
    const uint32_t right = px[5 * size_t(r.width) + size_t(r.width) - 5];
    EXPECT_LT((right & 0xff) + ((right >> 8) & 0xff) + ((right >> 16) & 0xff), 150u);
  }
  // A rotated phone video is shown upright: 192x108 stored with a quarter-turn display matrix is portrait.
  v.rotation = 90;
  test::write_media(dir + "/phone.mp4", "mp4", {t}, &v);
  media::VideoReader ph(dir + "/phone.mp4", 120);
  EXPECT_TRUE(ph.info().rotation == 90 || ph.info().rotation == 270) << ph.info().rotation;
  EXPECT_LT(ph.info().out_width, ph.info().out_height);
}

// End to end: generate from a video with a window and the side-by-side render, then render the same
// motion again beside the video with the start recorded in gestures.json.
TEST(SideBySide, GenerateAndRenderFromAVideo) {
  if (!fs::exists(exe())) GTEST_SKIP() << "ha2g not built";
  if (!fs::exists(default_model())) GTEST_SKIP() << "no default model";
  const std::string dir = test::temp_dir("media_cli");
  test::VideoTrack v;
  v.frames = 25 * 5;
  test::AudioTrack t;
  t.samples = speech(44100, 2);
  t.sample_rate = 44100;
  t.channels = 2;
  test::write_media(dir + "/talk.mp4", "mp4", {t}, &v);
  std::string out;
  int rc = test::run(exe() + " generate -q --model " + default_model() + " --video " + dir + "/talk.mp4" +
                         " --start 0.5 --duration 2 --render side-by-side --width 160 --height 120 --out " + dir + "/g",
                     &out);
  ASSERT_EQ(rc, 0) << out;
  Motion g = load_motion(dir + "/g/gestures.json");
  EXPECT_EQ(g.n_frames(), 30);
  EXPECT_DOUBLE_EQ(g.info["audio"]["start"].get<double>(), 0.5);
  EXPECT_EQ(g.info["audio"]["backend"], "ffmpeg");
  media::VideoReader sbs(dir + "/g/gestures.mp4", 120);
  EXPECT_EQ(sbs.info().out_width, 160 + 160);
  rc = test::run(exe() + " render -q --video " + dir + "/talk.mp4 --motion " + dir + "/g/gestures.json --height 120" +
                     " --width 160 --out " + dir + "/again.mp4",
                 &out);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("with the source's audio"), std::string::npos) << out;
  // The same speech as an m4a gives the same gestures as its WAV within the codec's loss.
  test::AudioTrack m4a = t;
  test::write_media(dir + "/talk.m4a", "ipod", {m4a});
  write_wav_file(dir + "/talk.wav", t.samples, 44100, 2);
  for (const char* f : {"talk.wav", "talk.m4a"}) {
    rc = test::run(exe() + " generate -q --model " + default_model() + " --speaker 1 --seed 3 --quirk eps_in_eval=false" +
                       " --formats npy,json --audio " + dir + "/" + f + " --out " + dir + "/o_" + f,
                   &out);
    ASSERT_EQ(rc, 0) << out;
  }
  Motion a = load_motion(dir + "/o_talk.wav/gestures.json"), b = load_motion(dir + "/o_talk.m4a/gestures.json");
  ASSERT_EQ(a.n_frames(), b.n_frames());
  const double mean_diff = (a.normalized - b.normalized).abs().mean().item<double>();
  const double spread = a.normalized.std().item<double>();
  std::printf("[ media ] gestures from m4a vs wav: mean |diff| %.4f (motion std %.4f)\n", mean_diff, spread);
  EXPECT_LT(mean_diff, 0.25 * spread);
}
