// Tests of the audio front-end: wav decoding/encoding, resampling, librosa-compatible mel/dB/onsets.
#include <c10/util/Half.h>
#include <gtest/gtest.h>

#include <chrono>
#include <ctime>
#include <cmath>
#include <fstream>
#include <random>

#include "audio/audio.h"
#include "common/error.h"
#include "io/safetensors.h"
#include "testing.h"

using namespace ha2g;

namespace {

// A WAV image built by hand: format tag 1 (PCM) or 3 (float), any fmt chunk size (16 or 18).
std::string wav_bytes(int tag, int channels, int rate, int bits, const std::string& data, int fmt_size = 16,
                      int64_t claimed_data = -1) {
  auto u32 = [](uint32_t v) { return std::string{char(v), char(v >> 8), char(v >> 16), char(v >> 24)}; };
  auto u16 = [](uint16_t v) { return std::string{char(v), char(v >> 8)}; };
  std::string fmt = u16(uint16_t(tag)) + u16(uint16_t(channels)) + u32(uint32_t(rate)) +
                    u32(uint32_t(rate * channels * bits / 8)) + u16(uint16_t(channels * bits / 8)) + u16(uint16_t(bits));
  if (fmt_size == 18) fmt += u16(0);
  uint32_t dsize = claimed_data >= 0 ? uint32_t(claimed_data) : uint32_t(data.size());
  std::string body = "WAVE" + std::string("fmt ") + u32(uint32_t(fmt.size())) + fmt + "data" + u32(dsize) + data;
  return "RIFF" + u32(uint32_t(body.size())) + body;
}

void write_bytes(const std::string& path, const std::string& b) {
  std::ofstream o(path, std::ios::binary);
  o.write(b.data(), std::streamsize(b.size()));
}

std::vector<float> sine(double freq, int sr, int64_t n, double amp = 0.5) {
  std::vector<float> x(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) x[size_t(i)] = float(amp * std::sin(2 * M_PI * freq * double(i) / sr));
  return x;
}

std::vector<float> to_vec(const torch::Tensor& t) {
  torch::Tensor c = t.to(torch::kFloat32).contiguous().reshape({-1});
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

std::string fixture(const std::string& name) { return test::shared_dir() + "/parity/audio/" + name; }

}  // namespace

TEST(Wav, Pcm16RoundTripAndFloatExact) {
  std::string dir = test::temp_dir("wav_rt");
  std::vector<float> x = sine(440, 16000, 1600);
  write_wav(dir + "/a.wav", x, 16000, WavEncoding::kPcm16);
  Audio a = load_audio(dir + "/a.wav");
  ASSERT_EQ(a.sample_rate, 16000);
  ASSERT_EQ(a.channels, 1);
  ASSERT_EQ(a.frames(), 1600);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(a.samples[i], x[i], 1.0 / 32768 + 1e-7);
  // Float WAVs carry the samples exactly, stereo interleaved.
  std::vector<float> st = {0.5f, -0.25f, 0.125f, 1.5f, -1.0f, 0.0f};
  write_wav(dir + "/s.wav", st.data(), 3, 44100, 2, WavEncoding::kFloat32);
  Audio b = load_audio(dir + "/s.wav");
  EXPECT_EQ(b.channels, 2);
  EXPECT_EQ(b.sample_rate, 44100);
  EXPECT_EQ(b.samples, st);
  EXPECT_FALSE(std::filesystem::exists(dir + "/s.wav.tmp." + std::to_string(::getpid())));
}

TEST(Wav, HandMadeFormats) {
  std::string dir = test::temp_dir("wav_fmt");
  // int24 stereo: L = 2^22 (0.5), R = −2^21 (−0.25).
  std::string d24;
  for (int i = 0; i < 4; ++i) {
    int32_t l = 1 << 22, r = -(1 << 21);
    for (int32_t v : {l, r}) d24 += std::string{char(v & 0xFF), char((v >> 8) & 0xFF), char((v >> 16) & 0xFF)};
  }
  write_bytes(dir + "/i24.wav", wav_bytes(1, 2, 22050, 24, d24));
  Audio a = load_audio(dir + "/i24.wav");
  ASSERT_EQ(a.channels, 2);
  ASSERT_EQ(a.frames(), 4);
  EXPECT_FLOAT_EQ(a.samples[0], 0.5f);
  EXPECT_FLOAT_EQ(a.samples[1], -0.25f);
  std::vector<float> mono = downmix_mean(a);
  EXPECT_FLOAT_EQ(mono[0], 0.125f);
  // IEEE float with a 16-byte fmt chunk (no cbSize), as many real-world writers produce.
  std::string df;
  for (float v : {0.25f, -0.5f, 0.75f}) df += std::string(reinterpret_cast<const char*>(&v), 4);
  write_bytes(dir + "/f32.wav", wav_bytes(3, 1, 8000, 32, df, 16));
  Audio b = load_audio(dir + "/f32.wav");
  EXPECT_EQ(b.samples, (std::vector<float>{0.25f, -0.5f, 0.75f}));
  // int16 via the in-memory decoder.
  std::string d16 = {char(0x00), char(0x40), char(0x00), char(0xC0)};  // 16384, −16384
  Audio c = decode_audio(wav_bytes(1, 1, 16000, 16, d16), "mem.wav");
  EXPECT_EQ(c.samples, (std::vector<float>{0.5f, -0.5f}));
}

TEST(Wav, BadInputIsOneLineErrorNamingTheFile) {
  std::string dir = test::temp_dir("wav_bad");
  auto expect_error = [](const std::string& path) {
    try {
      load_audio(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_EQ(e.where(), path);
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
  };
  expect_error(dir + "/missing.wav");
  expect_error(dir);  // a directory
  write_bytes(dir + "/text.wav", "this is not a wav file at all, just some text\n");
  expect_error(dir + "/text.wav");
  write_bytes(dir + "/empty.wav", "");
  expect_error(dir + "/empty.wav");
  write_bytes(dir + "/zero.wav", wav_bytes(1, 1, 16000, 16, ""));
  expect_error(dir + "/zero.wav");
  std::string full = wav_bytes(1, 1, 16000, 16, std::string(2000, '\0'));
  write_bytes(dir + "/trunc.wav", full.substr(0, 30));  // cut inside the fmt chunk
  expect_error(dir + "/trunc.wav");
  write_bytes(dir + "/claims.wav", wav_bytes(1, 1, 16000, 16, "", 16, 1 << 30));  // claims 1 GB, has none
  expect_error(dir + "/claims.wav");
  EXPECT_THROW(decode_audio("RIFF\x10\0\0\0WAVEjunk", "mem"), Error);
}

TEST(Wav, ShorterThanItsHeaderIsReadWithAWarning) {
  // #11: a recording or download cut short gives gestures for what is there, and the user is told.
  std::string dir = test::temp_dir("wav_short");
  std::string pcm;  // 1 s of a 220 Hz tone, 16-bit
  for (float v : sine(220, 16000, 16000)) {
    const int16_t q = int16_t(std::lround(v * 32767));
    pcm.append(reinterpret_cast<const char*>(&q), 2);
  }
  write_bytes(dir + "/full.wav", wav_bytes(1, 1, 16000, 16, pcm));
  write_bytes(dir + "/cut.wav", wav_bytes(1, 1, 16000, 16, pcm, 16, 2 * int64_t(pcm.size())));  // says 2 s
  EXPECT_TRUE(open_sndfile(dir + "/full.wav")->info().warnings.empty());
  const auto w = open_sndfile(dir + "/cut.wav")->info().warnings;
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("truncated: the header declares 2.00 s of audio, the file holds 1.00 s"), std::string::npos) << w[0];
  EXPECT_EQ(load_audio_16k(dir + "/cut.wav").size(), 16000u);
}

// #14 finding 6: a small file that decodes to hours of audio is refused by its header (a 7 MB FLAC of 10 h
// of silence took > 4.5 GB before), and huge finite samples (inf power, NaN features) are an error.
TEST(Wav, LongAudioAndHugeSamplesAreRefused) {
  auto refused = [](const std::string& bytes, const std::string& name, const std::string& what) {
    try {
      decode_audio(bytes, name);
      ADD_FAILURE() << name << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  // 5 hours at 1 Hz: 18000 frames, 36 kB — longer than the 4 h default, though tiny.
  const std::string five_hours = wav_bytes(1, 1, 1, 16, std::string(2 * 5 * 3600, '\0'));
  refused(five_hours, "long.wav", "more than the");
  AudioLimits six_hours;
  six_hours.max_seconds = 6 * 3600;
  EXPECT_EQ(decode_audio(five_hours, "long.wav", six_hours).frames(), 5 * 3600);
  float big[2] = {0.25f, 1e17f};
  refused(wav_bytes(3, 1, 16000, 32, std::string(reinterpret_cast<const char*>(big), sizeof(big))), "huge.wav",
          "out of range");
  AudioLimits mono;
  mono.max_channels = 1;
  EXPECT_THROW(decode_audio(wav_bytes(1, 2, 16000, 16, std::string(8, '\0')), "stereo.wav", mono), Error);
}

TEST(Wav, SharedFilesLoad) {
  HA2G_REQUIRE_SHARED("data/speech/jfk_float32_shortfmt.wav");
  const std::string sp = test::shared_dir() + "/data/speech/";
  std::vector<float> f = load_audio_16k(sp + "jfk_float32_shortfmt.wav");
  std::vector<float> i = load_audio_16k(sp + "jfk.wav");
  ASSERT_EQ(f.size(), 176000u);
  ASSERT_EQ(i.size(), f.size());
  double md = 0;
  for (size_t k = 0; k < f.size(); ++k) md = std::max(md, double(std::fabs(f[k] - i[k])));
  EXPECT_LE(md, 1e-7);
  Audio st = load_audio(sp + "trinity_audio3_20sec.wav");
  EXPECT_EQ(st.channels, 2);
  EXPECT_EQ(st.sample_rate, 44100);
}

TEST(Resample, FilterTableMatchesResampy) {
  const SincFilter& f = resampy_filter(Resampler::kResampy022);
  ASSERT_EQ(f.half_window.size(), 32769u);
  EXPECT_EQ(f.precision, 512);
  EXPECT_NEAR(f.half_window[0], 0.9475937167399596, 1e-15);  // rolloff · sinc(0) · kaiser(0)
  HA2G_REQUIRE_SHARED("parity/audio/mel_basis.safetensors");
  TensorFile t = load_safetensors(fixture("mel_basis.safetensors"));
  torch::Tensor ref = t.at("out.resampy_kaiser_best_half_window");
  torch::Tensor got = torch::tensor(f.half_window, torch::kFloat64);
  EXPECT_LE((got - ref).abs().max().item<double>(), 1e-15);
}

TEST(Resample, SineSurvivesAndLengthsFollowLibrosa) {
  std::vector<float> x = sine(1000, 48000, 4801);
  for (Resampler r : {Resampler::kResampy022, Resampler::kResampy042, Resampler::kSoxrHQ}) {
    std::vector<float> y = resample(x, 48000, 16000, r);
    ASSERT_EQ(y.size(), 1601u) << resampler_name(r);  // ceil(4801 / 3)
    std::vector<float> ref = sine(1000, 16000, 1601);
    double err = 0;
    for (size_t i = 200; i < 1400; ++i) err = std::max(err, double(std::fabs(y[i] - ref[i])));
    EXPECT_LT(err, 2e-3) << resampler_name(r);
  }
  std::vector<float> up = resample(sine(440, 8000, 800), 8000, 16000);
  EXPECT_EQ(up.size(), 1600u);
  EXPECT_EQ(resample(x, 48000, 48000), x);
  EXPECT_THROW(resample(x, 0, 16000), Error);
  EXPECT_THROW(resample(nullptr, 0, 48000, 16000), Error);
  EXPECT_EQ(parse_resampler("soxr_hq"), Resampler::kSoxrHQ);
  EXPECT_THROW(parse_resampler("linear"), Error);
}

TEST(Resample, MatchesLibrosaOnSpeech) {
  HA2G_REQUIRE_SHARED("parity/audio/bobby_48k.safetensors");
  TensorFile t = load_safetensors(fixture("bobby_48k.safetensors"));
  std::vector<float> y = resample(to_vec(t.at("in.audio_native")), 48000, 16000);
  torch::Tensor got = torch::tensor(y);
  EXPECT_LE((got - t.at("out.resampled_16k")).abs().max().item<double>(), 1e-6);
}

TEST(Mel, ShapesRangeAndToneBand) {
  std::vector<float> x = sine(1000, 16000, 16000);
  torch::Tensor db = log_mel_db(x);
  ASSERT_EQ(db.sizes(), (std::vector<int64_t>{128, 1 + 16000 / 512}));
  EXPECT_LE(db.max().item<float>(), 1e-4f);
  EXPECT_GE(db.min().item<float>(), -80.0f - 1e-4f);
  // The band holding 1 kHz is the loudest in a middle frame.
  std::vector<double> edges = mel_frequencies(130, 0, 8000);
  int64_t band = 0;
  while (!(edges[size_t(band)] < 1000 && 1000 <= edges[size_t(band + 2)] && edges[size_t(band + 1)] <= 1000 + 40)) ++band;
  int64_t arg = db.select(1, 15).argmax().item<int64_t>();
  EXPECT_LE(std::abs(arg - band), 1);
  MelOptions o;
  o.float16_output = true;
  torch::Tensor h = log_mel_db(x, o);
  EXPECT_TRUE(torch::equal(h, h.to(torch::kHalf).to(torch::kFloat32)));
  EXPECT_THROW(log_mel_db(nullptr, 0), Error);
  std::vector<float> bad = {0.f, NAN, 0.f};
  EXPECT_THROW(log_mel_db(bad), Error);
  // Very short inputs follow librosa: 300 samples → 1 frame (reflect padding repeats).
  EXPECT_EQ(log_mel_db(sine(300, 16000, 300)).size(1), 1);
  EXPECT_EQ(log_mel_db(std::vector<float>{0.5f}).size(1), 1);
}

TEST(Mel, MatchesLibrosaFixture) {
  HA2G_REQUIRE_SHARED("parity/audio/jfk_36267_at16000.safetensors");
  TensorFile t = load_safetensors(fixture("jfk_36267_at16000.safetensors"));
  std::vector<float> x = to_vec(t.at("in.audio"));
  torch::Tensor P = mel_power(x.data(), int64_t(x.size()));
  torch::Tensor E = t.at("out.mel_power");
  torch::Tensor mask = E > 1e-6 * E.max();
  EXPECT_LE(((P - E).abs() / E.abs()).masked_select(mask).max().item<double>(), 1e-5);
  EXPECT_LE((power_to_db(P) - t.at("out.mel_db")).abs().max().item<double>(), 1e-4);
  MelOptions f16;
  f16.float16_audio = true;
  EXPECT_LE((log_mel_db(x, f16) - t.at("f16in.mel_db")).abs().max().item<double>(), 1e-4);
  torch::Tensor env = onset_strength(x.data(), int64_t(x.size()));
  EXPECT_LE((env - t.at("out.onset_env")).abs().max().item<double>(), 1e-5);
  std::vector<int64_t> fr = onset_frames_from_envelope(env);
  torch::Tensor ef = t.at("out.onset_frames");
  ASSERT_EQ(int64_t(fr.size()), ef.numel());
  for (size_t i = 0; i < fr.size(); ++i) EXPECT_EQ(fr[i], ef[int64_t(i)].item<int64_t>());
  std::vector<int64_t> fr9 = onset_frames(x.data(), int64_t(x.size()), OnsetOptions::librosa_0_9_2());
  EXPECT_EQ(int64_t(fr9.size()), t.at("alt_v092.onset_frames").numel());
}

TEST(Onset, ClicksAndSilence) {
  const int sr = 16000;
  std::vector<float> x(size_t(3 * sr), 0.0f);
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0.f, 1e-4f);
  for (float& v : x) v = g(rng);
  std::vector<double> clicks = {0.5, 1.25, 2.0};
  for (double t : clicks)
    for (int k = 0; k < 32; ++k) x[size_t(t * sr) + size_t(k)] += float(0.9 * std::exp(-k / 4.0) * std::cos(M_PI * k / 2));
  std::vector<double> times = onset_times(x.data(), int64_t(x.size()));
  // Every click is found within the envelope's documented two-frame delay (+ one frame of slack).
  for (double c : clicks) {
    bool found = false;
    for (double t : times) found = found || (t >= c - 0.04 && t <= c + 3 * 512.0 / sr + 0.04);
    EXPECT_TRUE(found) << "click at " << c;
  }
  std::vector<float> silence(8000, 0.0f);
  EXPECT_TRUE(onset_frames(silence.data(), 8000).empty());
  EXPECT_TRUE(onset_frames(x.data(), 800).empty());  // T <= 3: all-zero envelope
  EXPECT_EQ(frames_to_time({3}, 16000, 512)[0], 0.096);
}

TEST(Audio, SixtySecondsIsFast) {
  std::vector<float> x(size_t(60 * 16000));
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  for (float& v : x) v = u(rng);
  // CPU time (all threads), not wall time: the suite often runs on a loaded machine.
  const std::clock_t c0 = std::clock();
  auto t0 = std::chrono::steady_clock::now();
  torch::Tensor db = log_mel_db(x);
  std::vector<int64_t> on = onset_frames(x.data(), int64_t(x.size()));
  double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(db.size(1), 1 + 960000 / 512);
  EXPECT_LT(cpu, 2.0) << "mel + onsets of 60 s took " << cpu << " s of CPU (" << wall << " s wall)";
  RecordProperty("cpu_seconds", std::to_string(cpu));
  RecordProperty("wall_seconds", std::to_string(wall));
}
