// Tests of word timings (TextGrid/JSON/TSV readers, normalisation, validation, frame slots) and TTS.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "common/error.h"
#include "testing.h"
#include "text/tts.h"
#include "text/words.h"

using namespace ha2g;

namespace {
const char* kShortTg =
    "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n2.3\n<exists>\n2\n"
    "\"TextTier\"\n\"beats\"\n0\n2.3\n1\n1.0\n\"x\"\n"
    "\"IntervalTier\"\n\"phones\"\n0\n2.3\n3\n0\n0.5\n\"\"\n0.5\n1.2\n\"Hello,\"\n1.2\n2.3\n\"WORLD\"\"s\"\n";

std::string long_tg(const std::string& tier, const std::string& body, int n) {
  return "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0 \nxmax = 3 \ntiers? <exists> \nsize = 1 \n"
         "item []: \n    item [1]:\n        class = \"IntervalTier\" \n        name = \"" + tier +
         "\" \n        xmin = 0 \n        xmax = 3 \n        intervals: size = " + std::to_string(n) + " \n" + body;
}
std::string interval(int i, double a, double b, const std::string& t) {
  return "        intervals [" + std::to_string(i) + "]:\n            xmin = " + std::to_string(a) +
         " \n            xmax = " + std::to_string(b) + " \n            text = \"" + t + "\" \n";
}
void expect_error_mentions(const std::function<void()>& f, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << "no error (expected '" << what << "')";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Words, Normalisation) {
  EXPECT_EQ(normalize_string("  Hello, World!  "), "hello , world !");
  EXPECT_EQ(normalize_string("Don't stop"), "dont stop");
  EXPECT_EQ(normalize_string("Café-au-lait"), "cafe au lait");
  EXPECT_EQ(normalize_word("Hello,"), "hello");
  EXPECT_EQ(normalize_word("\"WORLD\"s"), "world s");  // quotes become spaces, as in the dataset
  EXPECT_EQ(normalize_word("ÉCOLE"), "ecole");
  EXPECT_EQ(normalize_word("..."), "");
  EXPECT_EQ(normalize_word("42"), "");
}

// A word that normalises to a silence marker is dropped like the marker itself, so what the reader gives
// reads back the same after writing (fuzz/regressions/fuzz_words/normalises-to-silence-marker.bin).
TEST(Words, WordsNormalisingToASilenceMarkerAreDropped) {
  const auto w = parse_words(std::string("0\t0.5\tSP.\n0.5\t0.7\t\0sp\n0.7\t0.9\thello\n", 36), "w.tsv", {});
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].word, "hello");
  for (WordFormat f : {WordFormat::kJson, WordFormat::kTsv}) {
    WordWriteOptions o;
    o.format = f;
    WordReadOptions r;
    r.format = f;
    EXPECT_EQ(parse_words(format_words(w, o), "back", r).size(), w.size());
  }
}

TEST(Words, TextGridShortFormatFallsBackToFirstIntervalTier) {
  std::vector<Word> w = parse_words(kShortTg, "a.TextGrid");
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].word, "hello");
  EXPECT_DOUBLE_EQ(w[0].start, 0.5);
  EXPECT_DOUBLE_EQ(w[0].end, 1.2);
  EXPECT_EQ(w[1].word, "world s");
  WordReadOptions raw;
  raw.normalize = false;
  EXPECT_EQ(parse_words(kShortTg, "a.TextGrid", raw)[1].word, "WORLD\"s");
  raw.tier = "beats";
  expect_error_mentions([&] { parse_words(kShortTg, "a.TextGrid", raw); }, "point tier");
  raw.tier = "nope";
  expect_error_mentions([&] { parse_words(kShortTg, "a.TextGrid", raw); }, "no tier named");
}

TEST(Words, TextGridLongFormatAndUtf16) {
  std::string tg = long_tg("words", interval(1, 0, 1, "") + interval(2, 1, 1.5, "so") + interval(3, 1.5, 3, "sil"), 3);
  std::vector<Word> w = parse_textgrid(tg, "x");
  ASSERT_EQ(w.size(), 2u);  // the empty interval is skipped by the reader, "sil" by parse_words
  EXPECT_EQ(parse_words(tg, "x.TextGrid").size(), 1u);
  // The same as UTF-16LE with a BOM (what Praat writes for non-ASCII text).
  std::string u16 = "\xFF\xFE";
  for (char c : tg) u16 += std::string{c, '\0'};
  EXPECT_EQ(parse_words(u16, "x.TextGrid").size(), 1u);
}

TEST(Words, MalformedTextGrids) {
  std::string good = long_tg("words", interval(1, 0, 1, "a"), 1);
  expect_error_mentions([&] { parse_textgrid(good.substr(0, good.size() - 20), "t"); }, "t: ");
  expect_error_mentions([&] { parse_textgrid(long_tg("words", interval(1, 0, 1, "a"), 1000000), "t"); }, "exceeds");
  expect_error_mentions([&] { parse_textgrid("File type = \"ooTextFile\"\nObject class = \"Sound\"\n", "t"); },
                        "not a TextGrid");
  expect_error_mentions([&] { parse_textgrid("File type = \"ooTextFile\"\nObject class = \"TextGrid\n", "t"); },
                        "unterminated");
  expect_error_mentions([&] { parse_textgrid("ooBinaryFile\x08TextGrid", "t"); }, "binary");
  expect_error_mentions([&] { parse_textgrid("", "t"); }, "truncated");
  std::string unsorted = long_tg("words", interval(1, 1, 2, "b") + interval(2, 0, 1, "a"), 2);
  expect_error_mentions([&] { parse_words(unsorted, "u.TextGrid"); }, "not sorted");
  std::string backwards = long_tg("words", interval(1, 2, 1, "b"), 1);
  expect_error_mentions([&] { parse_words(backwards, "b.TextGrid"); }, "> end");
}

TEST(Words, SharedTextGrids) {
  HA2G_REQUIRE_SHARED("data/speech/2_scott_0_2_2.TextGrid");
  const std::string sp = test::shared_dir() + "/data/speech/";
  std::vector<Word> w = load_words(sp + "2_scott_0_2_2.TextGrid");
  ASSERT_GT(w.size(), 100u);
  EXPECT_EQ(w[0].word, "so");
  EXPECT_DOUBLE_EQ(w[0].start, 1.45);
  EXPECT_DOUBLE_EQ(w[0].end, 1.87);
  EXPECT_EQ(w[1].word, "when");
  for (const Word& x : w) EXPECT_FALSE(x.word.empty());
  std::vector<Word> b = load_words(sp + "praatio_bobby_words.TextGrid");  // tier named "word"
  ASSERT_GE(b.size(), 4u);
  EXPECT_EQ(b[0].word, "bobby");
  EXPECT_EQ(b[1].word, "ripped");
}

TEST(Words, JsonAndGentle) {
  std::vector<Word> a = parse_words(R"([{"word": "Hi", "start": 0.1, "end": 0.3}, {"word": "there", "start": 0.3, "end": 0.6}])", "a.json");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].word, "hi");
  std::vector<Word> g = parse_words(
      R"({"transcript": "a b", "words": [{"word": "A", "alignedWord": "a", "case": "success", "start": 0, "end": 0.2},
           {"word": "b", "case": "not-found-in-audio"}]})", "g.json");
  ASSERT_EQ(g.size(), 1u);
  expect_error_mentions([] { parse_words("[{\"word\": \"x\"}]", "m.json"); }, "missing numeric");
  expect_error_mentions([] { parse_words("[{\"word\": 1, \"start\": 0, \"end\": 1}]", "m.json"); }, "missing string");
  expect_error_mentions([] { parse_words("{\"words\": [", "m.json"); }, "invalid JSON");
  expect_error_mentions([] { parse_words("{\"w\": []}", "m.json"); }, "\"words\"");
}

TEST(Words, Tsv) {
  std::vector<Word> a = parse_words("0.0\t0.5\tHello\n\n# comment\n0.5\t1.0\tworld\n", "a.tsv");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[1].word, "world");
  std::vector<Word> h = parse_words("word\tstart\tend\r\nyes\t1\t2\r\n", "h.tsv");
  ASSERT_EQ(h.size(), 1u);
  EXPECT_DOUBLE_EQ(h[0].start, 1.0);
  expect_error_mentions([] { parse_words("0\tx\tword\n", "b.tsv"); }, "b.tsv:1: invalid end");
  expect_error_mentions([] { parse_words("0\t1\n", "b.tsv"); }, "field");
  expect_error_mentions([] { parse_words("0\tnan\tw\n", "b.tsv"); }, "non-finite");
  expect_error_mentions([] { load_words("/nonexistent/words.tsv"); }, "/nonexistent/words.tsv");
}

TEST(Words, FrameSlotsFollowThePublishedRule) {
  std::vector<Word> w = {{"early", 0.5, 1.05}, {"a", 1.1, 1.2}, {"b", 1.12, 1.3}, {"late", 1.0 + 34.0 / 15, 5.0},
                         {"gone", 0.1, 0.9}};
  auto idx = [](const std::string& s) -> int64_t { return s == "a" ? 7 : s == "b" ? 8 : s == "early" ? 5 : 3; };
  std::vector<int64_t> s = frame_word_slots(w, idx, 1.0, 1.0 + 34.0 / 15, 34, 1.0 / 15);
  ASSERT_EQ(s.size(), 34u);
  EXPECT_EQ(s[0], 5);  // began before t0 → slot 0
  EXPECT_EQ(s[1], 8);  // "a" (1.1 → slot 1) overwritten by "b" (1.12 → slot 1)
  for (size_t i = 2; i < 34; ++i) EXPECT_EQ(s[i], 0) << i;
  // Training windows: frame_duration from the 42-frame window, in double.
  double t0 = 2.0, te = 2.0 + 42.0 / 15, fd = (te - t0) * (34.0 / 42) / 34;
  std::vector<int64_t> s2 = frame_word_slots({{"x", t0 + 33.5 * fd, te}, {"y", t0 + 34.2 * fd, te}}, idx, t0, te, 34, fd);
  EXPECT_EQ(s2[33], 3);
  EXPECT_THROW(frame_word_slots(w, idx, 0, 1, 34, 0.0), Error);
}

TEST(Tts, SpeaksWithIncreasingWordTimes) {
  Speech sp;
  try {
    sp = speak("hello world this is a test");
  } catch (const Error& e) {
    GTEST_SKIP() << "espeak-ng unavailable: " << e.what();
  }
  EXPECT_EQ(sp.sample_rate, 16000);
  ASSERT_GT(sp.samples.size(), 8000u);
  ASSERT_EQ(sp.words.size(), 6u);
  const char* expect[] = {"hello", "world", "this", "is", "a", "test"};
  for (size_t i = 0; i < sp.words.size(); ++i) {
    EXPECT_EQ(sp.words[i].word, expect[i]);
    EXPECT_LE(sp.words[i].start, sp.words[i].end);
    EXPECT_LE(sp.words[i].end, sp.duration_s() + 1e-9);
    if (i > 0) {
      EXPECT_GT(sp.words[i].start, sp.words[i - 1].start);
    }
  }
  EXPECT_GT(sp.words.back().end, sp.words.back().start);
  SpeechOptions slow;
  slow.rate_wpm = 100;
  EXPECT_GT(speak("hello world this is a test", slow).duration_s(), sp.duration_s());
  // Words are the input's tokens even where espeak splits or shortens them.
  std::vector<Word> t = speak("It's 2026 - twenty-one.").words;
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].word, "It's");
  EXPECT_EQ(t[1].word, "2026");
  EXPECT_EQ(t[2].word, "twenty-one");
  expect_error_mentions([] { speak("   "); }, "empty text");
  SpeechOptions bad;
  bad.voice = "no-such-voice-xyz";
  expect_error_mentions([&] { speak("hello", bad); }, "voice");
}

TEST(WordsWrite, EveryFormatReadsBack) {
  const std::vector<Word> w = {{"Hello", 0.25, 0.6}, {"quote\"d", 0.6, 0.9}, {"world", 1.2, 1.7}};
  WordWriteOptions o;
  o.extra = nlohmann::json::array({{{"confidence", 0.9}}, {{"interpolated", true}}, nlohmann::json::object()});
  o.meta = {{"source", "test"}};
  o.duration = 2.5;
  const std::string d = ha2g::test::temp_dir("words_write");
  for (const char* name : {"w.json", "w.tsv", "w.TextGrid"}) {
    const std::string p = d + "/" + name;
    write_words(p, w, o);
    WordReadOptions r;
    r.normalize = false;
    const auto back = load_words(p, r);
    ASSERT_EQ(back.size(), w.size()) << name;
    for (size_t i = 0; i < w.size(); ++i) {
      EXPECT_EQ(back[i].word, w[i].word) << name;
      EXPECT_NEAR(back[i].start, w[i].start, 1e-9) << name;
      EXPECT_NEAR(back[i].end, w[i].end, 1e-9) << name;
    }
  }
  const auto j = nlohmann::json::parse(format_words(w, o));
  EXPECT_EQ(j["source"], "test");
  EXPECT_EQ(j["words"][0]["confidence"], 0.9);
  EXPECT_EQ(j["words"][1]["interpolated"], true);
  o.format = WordFormat::kTsv;
  EXPECT_EQ(format_words(w, o).rfind("start\tend\tword\tconfidence\tinterpolated\n", 0), 0u);
  // The TextGrid tiles [0, duration] with empty intervals in the gaps.
  o.format = WordFormat::kTextGrid;
  const std::string tg = format_words(w, o);
  EXPECT_NE(tg.find("xmax = 2.500"), std::string::npos);
  EXPECT_NE(tg.find("intervals: size = 6"), std::string::npos) << tg;
  o.extra = nlohmann::json::array();
  EXPECT_THROW(format_words(w, o), Error);
}
