// Speech recognition and forced alignment: settings, word error rate, tokens, pronunciations, speech
// detection; recognition and alignment of espeak-ng speech; every bad input of issue #15 (silence,
// music, another language, a wrong / empty / absurdly long transcript); real speech from ../shared; the
// `transcribe` and `generate` commands and `dataset build --words-from`.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "app/words.h"
#include "asr/g2p.h"
#include "asr/options.h"
#include "asr/segment.h"
#include "asr/transcribe.h"
#include "asr/wer.h"
#include "audio/audio.h"
#include "common/error.h"
#include "data/build.h"
#include "data/synth.h"
#include "testing.h"
#include "text/tts.h"
#include "text/words.h"

using namespace ha2g;
namespace fs = std::filesystem;

namespace {

bool have_model() {
  try {
    asr::AsrOptions o;
    o.hmm_path();
    o.lm_path();
    o.dict_path();
    return true;
  } catch (const Error&) {
    return false;
  }
}
#define REQUIRE_ASR_MODEL() \
  if (!have_model()) GTEST_SKIP() << "pocketsphinx-en-us is not installed (scripts/deps.txt installs it)"

asr::AsrOptions test_options() {
  asr::AsrOptions o;
  o.threads = 1;  // tests run beside each other on a small machine
  return o;
}

// The first n (all: −1) samples of x as a stream delivering at most `step` per read.
SampleSource read_in_steps(const std::vector<float>& x, int64_t step, int64_t n = -1) {
  const int64_t end = n < 0 ? int64_t(x.size()) : n;
  auto pos = std::make_shared<int64_t>(0);
  return [&x, pos, step, end](float* d, int64_t max) -> int64_t {
    const int64_t k = std::min<int64_t>({max, step, end - *pos});
    std::copy(x.begin() + *pos, x.begin() + *pos + k, d);
    *pos += k;
    return k;
  };
}

// One espeak-ng utterance (16 kHz) with its word events, cached per text and voice.
const Speech& spoken(const std::string& text, const std::string& voice = "en-us", int rate = 150) {
  static std::map<std::string, Speech> cache;
  const std::string key = voice + "|" + std::to_string(rate) + "|" + text;
  auto it = cache.find(key);
  if (it == cache.end()) {
    SpeechOptions so;
    so.voice = voice;
    so.rate_wpm = rate;
    it = cache.emplace(key, speak(text, so, 16000)).first;
  }
  return it->second;
}

const char* kSentence = "the weather is nice today so we walked to the park and played football with our friends";

std::vector<std::string> normalized(const std::vector<Word>& w) {
  std::vector<std::string> out;
  for (const auto& x : w) out.push_back(normalize_word(x.word));
  return out;
}

std::vector<std::string> split(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool mentions(const std::vector<std::string>& warnings, const std::string& what) {
  for (const auto& w : warnings)
    if (w.find(what) != std::string::npos) return true;
  return false;
}

// Chords with harmonics and a drum hit every 0.25 s: sound that is not speech.
std::vector<float> music(double seconds) {
  const int sr = 16000;
  std::vector<float> x(size_t(seconds * sr));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> noise(-1, 1);
  const double notes[] = {220.0, 277.18, 329.63, 440.0};
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = double(i) / sr, f0 = notes[int(t * 2) % 4];
    double v = 0;
    for (int h = 1; h <= 3; ++h) v += (0.3 / h) * (std::sin(2 * M_PI * f0 * h * t) + 0.5 * std::sin(2 * M_PI * f0 * 1.25 * h * t));
    v *= 0.6 + 0.4 * std::exp(-std::fmod(t * 2, 1.0) * 3);
    const double ph = std::fmod(t * 4, 1.0);
    if (ph < 0.05) v += noise(rng) * 0.5 * (1 - ph / 0.05);
    x[i] = float(std::clamp(v * 0.5, -1.0, 1.0));
  }
  return x;
}

double median_start_error(const std::vector<asr::TimedWord>& got, const std::vector<Word>& ref) {
  std::vector<double> e;
  for (size_t i = 0; i < std::min(got.size(), ref.size()); ++i) e.push_back(std::fabs(got[i].start - ref[i].start));
  std::sort(e.begin(), e.end());
  return e.empty() ? 1e9 : e[e.size() / 2];
}

std::string exe() { return test::binary_dir() + "/ha2g"; }

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

// ------------------------------------------------------------------------------------------ settings

TEST(AsrOptions, ConfigFileHoldsTheDefaults) {
  const asr::AsrOptions f = asr::load_asr_options(test::source_dir() + "/configs/asr.yml");
  EXPECT_EQ(asr::asr_options_to_json(f), asr::asr_options_to_json(asr::AsrOptions{}));
  EXPECT_NE(asr::asr_options_help().find("max_chunk_s (20.0)"), std::string::npos);
}

TEST(AsrOptions, BadSettingsAreOneLineErrors) {
  const std::string d = test::temp_dir("asr_opt");
  std::ofstream(d + "/a.yml") << "beam: 1e-40\nno_such_key: 3\n";
  try {
    asr::load_asr_options(d + "/a.yml");
    FAIL() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("a.yml:2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no_such_key"), std::string::npos) << e.what();
  }
  // The settings file goes through the configs' YAML guard: aliases refused, size bounded (both were read).
  std::ofstream(d + "/alias.yml") << "beam: &b 1e-40\nwbeam: *b\n";
  EXPECT_THROW(asr::load_asr_options(d + "/alias.yml"), Error);
  std::ofstream(d + "/key.yml") << "{[]: 1}\n";  // a key that is a list
  EXPECT_THROW(asr::load_asr_options(d + "/key.yml"), Error);
  std::ofstream(d + "/big.yml") << "# " << std::string(size_t(2) << 20, 'x') << "\n";
  EXPECT_THROW(asr::load_asr_options(d + "/big.yml"), Error);
  asr::AsrOptions o;
  asr::apply_asr_override(o, "max_chunk_s=15", "--asr-set");
  EXPECT_EQ(o.max_chunk_s, 15.0);
  EXPECT_THROW(asr::apply_asr_override(o, "max_chunk_s=abc", "--asr-set"), Error);
  EXPECT_THROW(asr::apply_asr_override(o, "max_chunk_s=1", "--asr-set"), Error);  // out of range
  EXPECT_THROW(asr::apply_asr_override(o, "threads", "--asr-set"), Error);
  o.model_dir = d + "/missing";
  EXPECT_THROW(o.hmm_path(), Error);
}

// ------------------------------------------------------------------------------------------ pieces

TEST(WordErrors, CountsAndMatches) {
  auto e = asr::word_errors(split("a b c d e"), split("a x c e f"));
  EXPECT_EQ(e.substitutions, 1);  // b → x
  EXPECT_EQ(e.deletions, 1);      // d
  EXPECT_EQ(e.insertions, 1);     // f
  EXPECT_NEAR(e.wer(), 0.6, 1e-12);
  ASSERT_EQ(e.matches.size(), 3u);
  EXPECT_EQ(e.matches[2], std::make_pair(int64_t(4), int64_t(3)));
  EXPECT_EQ(asr::word_errors({}, split("a b")).insertions, 2);
  EXPECT_EQ(asr::word_errors(split("a b"), {}).deletions, 2);
  // Long sequences take the banded path: a shifted copy still aligns exactly.
  std::vector<std::string> ref, hyp;
  for (int i = 0; i < 12000; ++i) ref.push_back("w" + std::to_string(i % 97));
  hyp = ref;
  hyp.erase(hyp.begin(), hyp.begin() + 40);
  auto big = asr::word_errors(ref, hyp);
  EXPECT_EQ(big.deletions, 40);
  EXPECT_EQ(big.substitutions + big.insertions, 0);
}

TEST(Transcript, Tokens) {
  EXPECT_EQ(asr::transcript_tokens("Well-known, it's 5 o'clock! 'Quoted'"),
            (std::vector<std::string>{"Well", "known", "it's", "5", "o'clock", "Quoted"}));
  EXPECT_TRUE(asr::transcript_tokens(" ,.;!? \n").empty());
  EXPECT_EQ(asr::transcript_tokens("café naïve")[0], "café");
  EXPECT_EQ(asr::transcript_tokens("don\u2019t \u2014 «so»"), (std::vector<std::string>{"don't", "so"}));
  const std::string d = test::temp_dir("asr_tr");
  std::ofstream(d + "/t.txt") << "hello world";
  EXPECT_EQ(asr::read_transcript(d + "/t.txt"), "hello world");
  EXPECT_EQ(asr::read_transcript("hello there"), "hello there");
  EXPECT_EQ(asr::read_transcript("Hello."), "Hello.");
  EXPECT_THROW(asr::read_transcript(d + "/missing.txt"), Error);
}

TEST(G2p, IpaToArpabet) {
  EXPECT_EQ(asr::ipa_to_arpabet({"h", "ə", "l", "ˈoʊ"}), "HH AH L OW");
  EXPECT_EQ(asr::ipa_to_arpabet({"tʃ", "ˈɜː", "tʃ"}), "CH ER CH");
  EXPECT_EQ(asr::ipa_to_arpabet({"f", "ˈaɪɚ"}), "F AY ER");
  EXPECT_EQ(asr::ipa_to_arpabet({"dʒ", "ˈʌ", "dʒ"}), "JH AH JH");
  EXPECT_EQ(asr::ipa_to_arpabet({"ˈ"}), "");
  // espeak-ng pronounces what no dictionary lists; numbers come out as words.
  EXPECT_EQ(asr::g2p_arpabet("hello"), "HH AH L OW");
  const std::string k = asr::g2p_arpabet("kubernetes");
  EXPECT_EQ(k.rfind("K Y UW", 0), 0u) << k;
  EXPECT_NE(asr::g2p_arpabet("1990").find("N AY N"), std::string::npos);
}

TEST(Segment, SilenceToneAndLongSound) {
  const int sr = 16000;
  asr::AsrOptions o;
  std::vector<float> x(size_t(sr * 6), 0.0f);
  EXPECT_TRUE(asr::speech_chunks(x.data(), int64_t(x.size()), sr, o).empty());
  for (size_t i = size_t(sr * 2); i < size_t(sr * 3); ++i) x[i] = 0.3f * float(std::sin(2 * M_PI * 200 * double(i) / sr));
  auto c = asr::speech_chunks(x.data(), int64_t(x.size()), sr, o);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(double(c[0].begin) / sr, 2.0 - o.pad_s, 0.02);
  EXPECT_NEAR(double(c[0].end) / sr, 3.0 + o.pad_s, 0.02);
  // 50 s of continuous sound: chunks no longer than max_chunk_s that tile it.
  std::vector<float> m = music(50);
  auto mc = asr::speech_chunks(m.data(), int64_t(m.size()), sr, o);
  ASSERT_GE(mc.size(), 3u);
  for (size_t i = 0; i < mc.size(); ++i) {
    EXPECT_LE(mc[i].seconds(sr), o.max_chunk_s + 1e-9);
    if (i > 0) EXPECT_EQ(mc[i].begin, mc[i - 1].end);
  }
}

// The energy track of a stream is that of the samples in memory, for any split into blocks.
TEST(Segment, EnergyMeterEqualsTheWholeTrackForAnySplit) {
  const int sr = 16000;
  asr::AsrOptions o;
  std::vector<float> m = music(7);
  m.resize(m.size() + 77, 0.01f);  // a partial last frame
  const asr::EnergyTrack want = asr::energy_track(m.data(), int64_t(m.size()), sr, o);
  for (int64_t step : {int64_t(1), int64_t(159), int64_t(160), int64_t(4097), int64_t(m.size())}) {
    asr::EnergyMeter meter(sr);
    for (int64_t at = 0; at < int64_t(m.size()); at += step)
      meter.push(m.data() + at, std::min<int64_t>(step, int64_t(m.size()) - at));
    EXPECT_EQ(meter.n_samples(), int64_t(m.size()));
    const asr::EnergyTrack got = meter.finish(o);
    EXPECT_EQ(got.db, want.db) << step;
    EXPECT_EQ(got.threshold_db, want.threshold_db) << step;
  }
}

// ------------------------------------------------------------------------------------------ recognition and alignment

// Speech read twice as a stream (any read size) gives recognize()'s words on all the samples.
TEST(Asr, RecognizesAStreamAsTheSamples) {
  REQUIRE_ASR_MODEL();
  std::vector<float> x = spoken(kSentence).samples;
  x.insert(x.begin(), size_t(16000 * 2), 0.0f);  // silence first: the second pass skips to the speech
  const asr::Transcript want = asr::recognize(x, test_options());
  int opened = 0;
  const std::function<SampleSource()> open = [&]() -> SampleSource {
    ++opened;
    return read_in_steps(x, 3000);
  };
  const asr::Transcript got = asr::recognize_stream(open, test_options());
  EXPECT_EQ(opened, 2);
  ASSERT_EQ(got.words.size(), want.words.size());
  for (size_t i = 0; i < got.words.size(); ++i) {
    EXPECT_EQ(got.words[i].word, want.words[i].word);
    EXPECT_EQ(got.words[i].start, want.words[i].start);
    EXPECT_EQ(got.words[i].end, want.words[i].end);
    EXPECT_EQ(got.words[i].confidence, want.words[i].confidence);
  }
  EXPECT_EQ(got.speech_seconds, want.speech_seconds);
  EXPECT_EQ(got.audio_seconds, want.audio_seconds);
  // Nothing to read, or a stream that is shorter the second time: one-line errors.
  const std::function<SampleSource()> empty = []() -> SampleSource { return [](float*, int64_t) { return int64_t(0); }; };
  EXPECT_THROW(asr::recognize_stream(empty, test_options()), Error);
  opened = 0;
  const std::function<SampleSource()> shrinking = [&]() -> SampleSource {
    return read_in_steps(x, int64_t(1) << 20, ++opened == 1 ? int64_t(x.size()) : int64_t(16000 * 2.5));
  };
  EXPECT_THROW(asr::recognize_stream(shrinking, test_options()), Error);
}

TEST(Asr, RecognizesSpeech) {
  REQUIRE_ASR_MODEL();
  // espeak-ng's voice is hard for an acoustic model trained on people: only the form is checked here,
  // the accuracy on real speech below (and in bench/bench_asr.cpp).
  const Speech& s = spoken(kSentence);
  const asr::Transcript t = asr::recognize(s.samples, test_options());
  EXPECT_EQ(t.source, "asr");
  ASSERT_GE(t.words.size(), 5u);
  for (size_t i = 0; i < t.words.size(); ++i) {
    EXPECT_GE(t.words[i].confidence, 0.0);
    EXPECT_LE(t.words[i].confidence, 1.0);
    EXPECT_LE(t.words[i].end, t.audio_seconds + 0.01);
    EXPECT_LT(t.words[i].start, t.words[i].end);
    if (i) EXPECT_LE(t.words[i - 1].end, t.words[i].start + 1e-9);
  }
  EXPECT_GT(t.speech_seconds, 3.0);
}

TEST(AsrRealSpeech, RecognizesJfk) {
  REQUIRE_ASR_MODEL();
  HA2G_REQUIRE_SHARED("data/speech/jfk.wav");
  const auto x = load_audio_16k(test::shared_dir() + "/data/speech/jfk.wav");
  const asr::Transcript t = asr::recognize(x, test_options());
  const auto ref = split("and so my fellow americans ask not what your country can do for you ask what you can do for your country");
  const auto e = asr::word_errors(ref, normalized(t.model_words()));
  EXPECT_LT(e.wer(), 0.5) << nlohmann::json(normalized(t.model_words())).dump();
  EXPECT_GE(t.mean_confidence, asr::AsrOptions{}.warn_confidence);
  EXPECT_TRUE(t.warnings.empty());
}

TEST(Asr, AlignsATranscript) {
  REQUIRE_ASR_MODEL();
  const Speech& s = spoken(kSentence);
  const asr::Transcript t = asr::align(s.samples, asr::transcript_tokens(kSentence), test_options());
  EXPECT_EQ(t.source, "aligned");
  ASSERT_EQ(t.words.size(), s.words.size());
  EXPECT_LE(t.n_interpolated, 1);
  // espeak-ng's word events are the reference (they mark where each word's sound starts).
  EXPECT_LT(median_start_error(t.words, s.words), 0.08);
  EXPECT_FALSE(mentions(t.warnings, "does not seem to match")) << nlohmann::json(t.warnings).dump();
  // Words the dictionary lacks are pronounced by espeak-ng and placed too.
  const std::string odd = "the zorblaxian weather is nice today";
  const Speech& s2 = spoken(odd);
  const asr::Transcript t2 = asr::align(s2.samples, asr::transcript_tokens(odd), test_options());
  ASSERT_EQ(t2.words.size(), 6u);
  EXPECT_FALSE(t2.words[1].interpolated);
  EXPECT_LT(std::fabs(t2.words[1].start - s2.words[1].start), 0.15);
}

// A transcript aligned to speech read as a stream (several readings, any read size) gets align()'s times.
TEST(Asr, AlignsAStreamAsTheSamples) {
  REQUIRE_ASR_MODEL();
  std::vector<float> x = spoken(kSentence).samples;
  x.insert(x.begin(), size_t(16000 * 2), 0.0f);
  const std::vector<std::string> tokens = asr::transcript_tokens(kSentence);
  const asr::Transcript want = asr::align(x, tokens, test_options());
  int opened = 0;
  const std::function<SampleSource()> open = [&]() -> SampleSource {
    ++opened;
    return read_in_steps(x, 2500);
  };
  const asr::Transcript got = asr::align_stream(open, tokens, test_options());
  EXPECT_GE(opened, 2);
  ASSERT_EQ(got.words.size(), want.words.size());
  for (size_t i = 0; i < got.words.size(); ++i) {
    EXPECT_EQ(got.words[i].word, want.words[i].word);
    EXPECT_EQ(got.words[i].start, want.words[i].start) << i;
    EXPECT_EQ(got.words[i].end, want.words[i].end) << i;
    EXPECT_EQ(got.words[i].interpolated, want.words[i].interpolated) << i;
  }
  EXPECT_EQ(got.heard, want.heard);
  EXPECT_EQ(got.n_interpolated, want.n_interpolated);
  EXPECT_EQ(got.warnings, want.warnings);
}

TEST(AsrBadInput, Silence) {
  REQUIRE_ASR_MODEL();
  const std::vector<float> x(16000 * 2, 0.0f);
  const asr::Transcript r = asr::recognize(x, test_options());
  EXPECT_TRUE(r.words.empty());
  EXPECT_TRUE(mentions(r.warnings, "no speech")) << nlohmann::json(r.warnings).dump();
  const asr::Transcript a = asr::align(x, {"hello", "world"}, test_options());
  ASSERT_EQ(a.words.size(), 2u);
  EXPECT_TRUE(a.words[0].interpolated && a.words[1].interpolated);
  EXPECT_LE(a.words[0].end, a.words[1].start + 1e-9);
  EXPECT_TRUE(mentions(a.warnings, "none of the 2")) << nlohmann::json(a.warnings).dump();
}

TEST(AsrBadInput, MusicAndAnotherLanguage) {
  REQUIRE_ASR_MODEL();
  const asr::Transcript m = asr::recognize(music(4), test_options());
  EXPECT_FALSE(m.warnings.empty()) << "music recognized as " << nlohmann::json(normalized(m.model_words())).dump();
  const Speech& de = spoken("Guten Tag. Ich spreche mit meinen Händen, und jedes Wort bekommt eine Geste.", "de");
  const asr::Transcript g = asr::recognize(de.samples, test_options());
  EXPECT_FALSE(g.warnings.empty()) << "German recognized as " << nlohmann::json(normalized(g.model_words())).dump()
                                   << " confidence " << g.mean_confidence;
}

TEST(AsrBadInput, WrongEmptyAndHugeTranscripts) {
  REQUIRE_ASR_MODEL();
  const Speech& s = spoken(kSentence);
  const std::string wrong = "quarterly revenue grew by seven percent because of strong demand in asian markets";
  const asr::Transcript w = asr::align(s.samples, asr::transcript_tokens(wrong), test_options());
  EXPECT_EQ(w.words.size(), 13u);
  EXPECT_TRUE(mentions(w.warnings, "does not seem to match")) << nlohmann::json(w.warnings).dump();

  const asr::Transcript e = asr::align(s.samples, {}, test_options());
  EXPECT_TRUE(e.words.empty());
  EXPECT_TRUE(mentions(e.warnings, "no words"));

  // 100 000 words for 2 s: refused at once, whatever the machine.
  const std::vector<std::string> huge(100000, "word");
  const std::vector<float> two(16000 * 2, 0.01f);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    asr::align(two, huge, test_options());
    FAIL() << "accepted";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("100000 words"), std::string::npos) << err.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
}

TEST(AsrBadInput, UnpronounceableWordsAreInterpolated) {
  REQUIRE_ASR_MODEL();
  asr::AsrOptions o = test_options();
  o.g2p = false;
  const std::string text = "the weather is qxzvbt nice today";
  const Speech& s = spoken("the weather is nice today");
  const asr::Transcript t = asr::align(s.samples, asr::transcript_tokens(text), o);
  ASSERT_EQ(t.words.size(), 6u);
  EXPECT_TRUE(t.words[3].interpolated);
  EXPECT_LE(t.n_interpolated, 3);
  for (size_t i = 1; i < t.words.size(); ++i) EXPECT_GE(t.words[i].start, t.words[i - 1].end - 1e-9) << i;
  EXPECT_GT(t.words[3].end, t.words[3].start);
  EXPECT_TRUE(mentions(t.warnings, "without a pronunciation"));
}

TEST(AsrRealSpeech, PraatBobbyAlignment) {
  REQUIRE_ASR_MODEL();
  HA2G_REQUIRE_SHARED("data/speech/praatio_bobby_words.TextGrid");
  const std::string d = test::shared_dir() + "/data/speech/";
  const auto ref = load_words(d + "praatio_bobby_words.TextGrid");
  const auto x = load_audio_16k(d + "praatio_bobby.wav");
  std::vector<std::string> tokens;
  for (const auto& w : ref) tokens.push_back(w.word);
  const asr::Transcript t = asr::align(x, tokens, test_options());
  ASSERT_EQ(t.words.size(), ref.size());
  EXPECT_EQ(t.n_interpolated, 0);
  EXPECT_LT(median_start_error(t.words, ref), 0.05);
}

// ------------------------------------------------------------------------------------------ pipeline words

TEST(AppWords, SourcesAndWordsJson) {
  REQUIRE_ASR_MODEL();
  const Speech& s = spoken(kSentence);
  WordsRequest r;
  r.asr_options = test_options();
  r.progress = false;
  r.asr = false;
  EXPECT_EQ(resolve_words(s.samples, r).source, "none");
  r.asr = true;
  const ResolvedWords a = resolve_words(s.samples, r);
  EXPECT_EQ(a.source, "asr");
  EXPECT_FALSE(a.words.empty());
  r.transcript = kSentence;
  const ResolvedWords b = resolve_words(s.samples, r);
  EXPECT_EQ(b.source, "aligned");
  EXPECT_EQ(normalized(b.words), split(kSentence));
  const std::string d = test::temp_dir("asr_app");
  const std::string path = write_words_json(d, b);
  const auto back = load_words(path);
  ASSERT_EQ(back.size(), b.words.size());
  EXPECT_NEAR(back[3].start, b.words[3].start, 0.0006);
  const auto j = nlohmann::json::parse(slurp(path));
  EXPECT_EQ(j["source"], "aligned");
  EXPECT_TRUE(j["words"][0].contains("interpolated"));
  r.words_file = path;
  EXPECT_THROW(resolve_words(s.samples, r), Error);  // words and a transcript: ambiguous
  r.transcript.clear();
  EXPECT_EQ(resolve_words(s.samples, r).source, "given");
  EXPECT_EQ(known_words(s.words, "tts").words.size(), s.words.size());
}

TEST(DatasetWordsFrom, AsrAndAlign) {
  REQUIRE_ASR_MODEL();
  const std::string d = test::temp_dir("asr_ds");
  data::SynthOptions so;
  so.minutes = 0.2;
  so.speakers = 1;
  so.clip_seconds = 6;
  so.progress = false;
  data::synth_corpus(d + "/clips", so);
  // Give every clip its transcript (the text of its words) and drop the word timings.
  auto clips = data::read_manifest(d + "/clips");
  for (auto& c : clips) {
    std::string text;
    for (const auto& w : c.words) text += (text.empty() ? "" : " ") + w.text;
    c.transcript = text;
    c.words.clear();
    c.inline_words = false;
  }
  data::write_manifest(d + "/clips", clips);
  data::BuildOptions o;
  o.progress = false;
  o.asr = test_options();
  try {
    data::build_dataset(d + "/clips", d + "/file", o);
    FAIL() << "built without words";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--words-from"), std::string::npos) << e.what();
  }
  o.words_from = "align";
  const auto ra = data::build_dataset(d + "/clips", d + "/aligned", o);
  ASSERT_TRUE(ra.contains("words_from"));
  EXPECT_EQ(ra["words_from"]["clips"].size(), clips.size());
  EXPECT_GT(ra["windows"]["stored"]["train"].get<int64_t>(), 0);
  o.words_from = "asr";
  const auto rr = data::build_dataset(d + "/clips", d + "/asr", o);
  EXPECT_EQ(rr["words_from"]["mode"], "asr");
  EXPECT_EQ(rr["options"]["words_from"], "asr");
}

// ------------------------------------------------------------------------------------------ commands

TEST(TranscribeCli, WritesEveryFormatAndFailsInOneLine) {
  REQUIRE_ASR_MODEL();
  if (!fs::exists(exe())) GTEST_SKIP() << "ha2g not built";
  const std::string d = test::temp_dir("asr_cli");
  const Speech& s = spoken(kSentence);
  write_wav(d + "/talk.wav", s.samples, 16000);
  std::ofstream(d + "/talk.txt") << kSentence << "\n";
  std::string out;
  ASSERT_EQ(test::run(exe() + " transcribe " + d + "/talk.wav --threads 1 -q --out " + d + "/w.json", &out), 0) << out;
  EXPECT_NE(out.find("recognized"), std::string::npos) << out;
  EXPECT_FALSE(load_words(d + "/w.json").empty());
  ASSERT_EQ(test::run(exe() + " transcribe " + d + "/talk.wav --threads 1 -q --transcript " + d + "/talk.txt --out " + d +
                          "/w.TextGrid",
                      &out),
            0)
      << out;
  EXPECT_EQ(normalized(load_words(d + "/w.TextGrid")), split(kSentence));
  ASSERT_EQ(test::run(exe() + " transcribe " + d + "/talk.wav --threads 1 --transcript \"" + kSentence + "\"", &out), 0);
  EXPECT_NE(out.find("start\tend\tword\tinterpolated"), std::string::npos) << out;
  // Bad inputs: one line, non-zero exit.
  EXPECT_NE(test::run(exe() + " transcribe " + d + "/talk.wav --transcript " + d + "/nope.txt", &out), 0);
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_NE(out.find("nope.txt"), std::string::npos);
  EXPECT_NE(test::run(exe() + " transcribe " + d + "/missing.wav", &out), 0);
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_NE(test::run(exe() + " transcribe " + d + "/talk.wav --asr-set beam=2", &out), 0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
}

TEST(GenerateCli, RecognizesByDefaultAndRecordsTheSource) {
  REQUIRE_ASR_MODEL();
  if (!fs::exists(exe())) GTEST_SKIP() << "ha2g not built";
  const std::string d = test::temp_dir("asr_gen");
  const Speech& s = spoken(kSentence);
  write_wav(d + "/talk.wav", s.samples, 16000);
  std::string out;
  const std::string base = exe() + " generate --audio " + d + "/talk.wav --formats json -q --threads 1 --out ";
  ASSERT_EQ(test::run(base + d + "/a", &out), 0) << out;
  auto g = nlohmann::json::parse(slurp(d + "/a/gestures.json"));
  EXPECT_EQ(g["settings"]["words"]["source"], "asr") << g["settings"].dump();
  EXPECT_GT(g["settings"]["n_words"].get<int64_t>(), 3);
  EXPECT_FALSE(load_words(d + "/a/words.json").empty());
  // The file is streamed (recognized from two readings of it): the words are those of the samples in memory.
  const asr::Transcript in_memory = asr::recognize(load_audio_16k(d + "/talk.wav"), test_options());
  const std::vector<Word> used = load_words(d + "/a/words.json");
  ASSERT_EQ(used.size(), in_memory.words.size());
  for (size_t i = 0; i < used.size(); ++i) EXPECT_EQ(used[i].word, in_memory.words[i].word);
  ASSERT_EQ(test::run(base + d + "/b --asr off", &out), 0) << out;
  g = nlohmann::json::parse(slurp(d + "/b/gestures.json"));
  EXPECT_EQ(g["settings"]["words"]["source"], "none");
  EXPECT_EQ(g["settings"]["n_words"], 0);
  EXPECT_FALSE(fs::exists(d + "/b/words.json"));
  ASSERT_EQ(test::run(base + d + "/c --transcript \"" + kSentence + "\"", &out), 0) << out;
  g = nlohmann::json::parse(slurp(d + "/c/gestures.json"));
  EXPECT_EQ(g["settings"]["words"]["source"], "aligned");
}
