// Recognition and forced alignment over bounded chunks and windows (see transcribe.h, docs/asr.md).
#include "asr/transcribe.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <thread>

#include "asr/g2p.h"
#include "asr/segment.h"
#include "asr/sphinx.h"
#include "asr/wer.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"

namespace ha2g::asr {
namespace {

constexpr int kRate = 16000;
constexpr double kFrame = 0.01;  // pocketsphinx's frame period (-frate 100)
constexpr double kMinWord = 0.05;  // duration given to an interpolated word when its neighbours touch

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string lower_ascii(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return s;
}

void check_length(int64_t n, const AsrOptions& o) {
  require(n > 0, "audio", "no samples");
  const double secs = double(n) / kRate;
  require(secs <= double(o.max_audio_s), "audio",
          fmt("%.0f s of audio is longer than the limit for speech recognition", secs) + " (max_audio_s = " +
              std::to_string(o.max_audio_s) + ")");
}

void check_audio(const std::vector<float>& x, const AsrOptions& o) { check_length(int64_t(x.size()), o); }

// Hands jobs 0..n−1 out to decoder threads, each job's samples read as it is taken, under one lock: a
// stream is then read forward in job order. stop() ends the handing out (a worker failed).
class JobQueue {
 public:
  JobQueue(size_t n, std::function<std::vector<int16_t>(size_t)> read) : n_(n), read_(std::move(read)) {}
  bool take(size_t* job, std::vector<int16_t>* pcm) {
    const std::lock_guard<std::mutex> lock(mu_);
    if (next_ >= n_) return false;
    *job = next_++;
    *pcm = read_(*job);
    return true;
  }
  void stop() {
    const std::lock_guard<std::mutex> lock(mu_);
    next_ = n_;
  }

 private:
  std::mutex mu_;
  size_t next_ = 0, n_;
  std::function<std::vector<int16_t>(size_t)> read_;
};

int decoder_threads(const AsrOptions& o, size_t jobs) {
  int n = o.threads > 0 ? int(o.threads) : int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, std::min({n, 4, int(jobs)}));
}

// The transcript word's dictionary pronunciations: as written (lower case), then without apostrophes and
// accents, then espeak-ng's.
std::vector<std::string> pronounce(SphinxDecoder& dec, const std::string& token, bool g2p) {
  std::vector<std::string> p = dec.pronunciations(lower_ascii(token));
  if (p.empty()) {
    const std::string n = normalize_word(token);
    if (!n.empty() && n.find(' ') == std::string::npos) p = dec.pronunciations(n);
  }
  if (p.empty() && g2p) {
    const std::string a = g2p_arpabet(token);
    if (!a.empty()) p.push_back(a);
  }
  return p;
}

// Spreads the times of unplaced words over the gap between their placed neighbours, by length in
// characters (a rough duration model that keeps the order).
void interpolate(std::vector<TimedWord>& w, const std::vector<char>& placed, double t_first, double t_last) {
  const size_t n = w.size();
  for (size_t i = 0; i < n;) {
    if (placed[i]) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < n && !placed[j]) ++j;
    double a = i > 0 ? w[i - 1].end : std::min(t_first, j < n ? w[j].start : t_first);
    const double b = j < n ? w[j].start : std::max(t_last, a);
    // No room between the neighbours (a skipped short word): take it from the end of the left one, up
    // to half of it, so that every word keeps a duration and its order.
    const double need = kMinWord * double(j - i);
    if (b - a < need && i > 0) {
      a = std::max(w[i - 1].start + 0.5 * (w[i - 1].end - w[i - 1].start), std::min(a, b - need));
      w[i - 1].end = a;
    }
    double chars = 0;
    for (size_t k = i; k < j; ++k) chars += double(std::max<size_t>(1, w[k].word.size()));
    double t = a;
    for (size_t k = i; k < j; ++k) {
      const double d = (b - a) * double(std::max<size_t>(1, w[k].word.size())) / chars;
      w[k].start = t;
      w[k].end = t + d;
      w[k].interpolated = true;
      t += d;
    }
    i = j;
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------ Transcript

nlohmann::json Transcript::info() const {
  nlohmann::json j{{"source", source},
                   {"n_words", words.size()},
                   {"audio_seconds", audio_seconds},
                   {"compute_seconds", compute_seconds},
                   {"recognizer", "pocketsphinx 5prealpha, en-us (CMU Sphinx)"},
                   {"warnings", warnings}};
  if (source == "asr") {
    j["speech_seconds"] = speech_seconds;
    j["mean_confidence"] = mean_confidence;
  } else {
    j["n_transcript_words"] = n_tokens;
    j["n_interpolated"] = n_interpolated;
    if (heard >= 0) j["heard_by_recognizer"] = heard;
  }
  return j;
}

std::vector<Word> Transcript::model_words() const {
  std::vector<Word> out;
  for (const TimedWord& w : words) {
    const std::string n = normalize_word(w.word);
    if (n.empty()) continue;
    // A transcript token such as "o'clock-ish" normalises to one word; "well known" cannot come out
    // of transcript_tokens, but a recognizer spelling could: keep its parts on the same time.
    size_t a = 0;
    while (a < n.size()) {
      size_t b = n.find(' ', a);
      if (b == std::string::npos) b = n.size();
      out.push_back({n.substr(a, b - a), w.start, w.end});
      a = b + 1;
    }
  }
  return out;
}

nlohmann::json Transcript::extras() const {
  nlohmann::json a = nlohmann::json::array();
  for (const TimedWord& w : words) {
    nlohmann::json e = nlohmann::json::object();
    if (w.confidence >= 0) e["confidence"] = std::round(w.confidence * 1000.0) / 1000.0;
    if (source == "aligned") e["interpolated"] = w.interpolated;
    a.push_back(std::move(e));
  }
  return a;
}

// ------------------------------------------------------------------------------------------ transcript text

std::vector<std::string> transcript_tokens(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    while (!cur.empty() && cur.back() == '\'') cur.pop_back();
    size_t a = 0;
    while (a < cur.size() && cur[a] == '\'') ++a;
    if (a < cur.size()) out.push_back(cur.substr(a));
    cur.clear();
  };
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    // Typographic punctuation separates words (U+0080–U+00BF: «», ¿, no-break space, ...;
    // U+2000–U+206F: dashes, quotes, ellipsis), except the curly apostrophes, which are apostrophes.
    if (c == 0xC2 && i + 1 < n) {
      flush();
      i += 2;
      continue;
    }
    if (c == 0xE2 && i + 2 < n && (static_cast<unsigned char>(text[i + 1]) & 0xFE) == 0x80) {
      const unsigned char b1 = static_cast<unsigned char>(text[i + 1]), b2 = static_cast<unsigned char>(text[i + 2]);
      if (b1 == 0x80 && (b2 == 0x98 || b2 == 0x99)) cur += '\'';
      else flush();
      i += 3;
      continue;
    }
    if (std::isalnum(c) || c == '\'' || c >= 0x80) cur += char(c);
    else flush();
    ++i;
  }
  flush();
  return out;
}

std::string read_transcript(const std::string& arg) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!arg.empty() && arg.size() < 4096 && fs::is_regular_file(arg, ec)) return read_file(arg, size_t(64) << 20);
  // A single "word" with a folder or a text-file extension was meant as a file.
  std::string ext = arg.find_first_of(" \t\n") == std::string::npos ? fs::path(arg).extension().string() : "";
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  const bool looks_like_path = arg.find_first_of(" \t\n") == std::string::npos &&
                               (arg.find('/') != std::string::npos || ext == ".txt" || ext == ".text" ||
                                ext == ".md" || ext == ".lab" || ext == ".srt");
  require(!looks_like_path, arg, "transcript file not found (pass the text itself, or an existing file)");
  return arg;
}

// ------------------------------------------------------------------------------------------ recognition

namespace {
// Speech as recognition and alignment read it: its length, its speech chunks (speech_chunks), and its
// samples [begin, end) as 16-bit PCM — from memory, or from a stream read forward (asked in increasing
// order; an earlier range starts a new reading) — called one range at a time.
struct SpeechInput {
  int64_t n = 0;
  std::vector<Span> chunks;
  std::function<std::vector<int16_t>(int64_t begin, int64_t end)> read;
};

SpeechInput speech_in_memory(const std::vector<float>& x, const AsrOptions& o) {
  SpeechInput in;
  in.n = int64_t(x.size());
  in.chunks = speech_chunks(x.data(), in.n, kRate, o);
  in.read = [&x](int64_t b, int64_t e) { return to_pcm16(x.data() + b, e - b); };
  return in;
}

// A first reading keeps only the 10 ms energies (the chunks); ranges are then read from further readings.
SpeechInput speech_from_stream(const std::function<SampleSource()>& open, const AsrOptions& o) {
  struct Reader {
    std::function<SampleSource()> open;
    SampleSource read;
    int64_t pos = 0;
    std::vector<float> buf = std::vector<float>(size_t(1) << 16), span;
  };
  auto r = std::make_shared<Reader>();
  r->open = open;
  EnergyMeter meter(kRate);
  {
    const SampleSource read = open();
    for (int64_t k; (k = read(r->buf.data(), int64_t(r->buf.size()))) > 0;) meter.push(r->buf.data(), k);
  }
  SpeechInput in;
  in.n = meter.n_samples();
  check_length(in.n, o);
  in.chunks = speech_chunks(meter.finish(o), in.n, kRate, o);
  in.read = [r](int64_t b, int64_t e) {
    if (!r->read || b < r->pos) r->read = r->open(), r->pos = 0;
    r->span.resize(size_t(e - b));
    while (r->pos < e) {
      const bool skip = r->pos < b;
      const int64_t want = skip ? std::min<int64_t>(int64_t(r->buf.size()), b - r->pos) : e - r->pos;
      float* dst = skip ? r->buf.data() : r->span.data() + (r->pos - b);
      const int64_t k = r->read(dst, want);
      require(k > 0, "audio", "the input ended early on a second reading (it changed while being read?)");
      r->pos += k;
    }
    return to_pcm16(r->span.data(), e - b);
  };
  return in;
}

// Recognition of the speech chunks; chunk c is read when a decoder takes it, in chunk order.
Transcript recognize_chunks(const SpeechInput& in, const AsrOptions& o, bool progress, double t0) {
  const int64_t n = in.n;
  const std::vector<Span>& chunks = in.chunks;
  const auto fetch = [&](size_t c) { return in.read(chunks[c].begin, chunks[c].end); };
  Transcript tr;
  tr.source = "asr";
  tr.audio_seconds = double(n) / kRate;
  for (const Span& s : chunks) tr.speech_seconds += s.seconds(kRate);
  if (chunks.empty()) {
    tr.warnings.push_back("no speech found in the audio (it is silent or very quiet): no words recognized");
    tr.compute_seconds = now_s() - t0;
    return tr;
  }
  // Model paths first: a missing model is one clear error, not one per thread.
  o.hmm_path();
  o.lm_path();
  o.dict_path();

  std::vector<std::vector<TimedWord>> per_chunk(chunks.size());
  JobQueue jobs(chunks.size(), fetch);
  std::mutex mu;
  std::exception_ptr error;
  Progress prog("recognize speech", int64_t(std::lround(tr.speech_seconds * 10)), progress);
  auto worker = [&] {
    try {
      SphinxDecoder dec(o, /*with_lm=*/true);
      size_t c;
      std::vector<int16_t> pcm;
      while (jobs.take(&c, &pcm)) {
        const Span& s = chunks[c];
        const double off = double(s.begin) / kRate;
        for (const SphinxSegment& g : dec.recognize(pcm.data(), pcm.size())) {
          if (g.filler) continue;
          TimedWord w{g.word, off + g.start_frame * kFrame, off + (g.end_frame + 1) * kFrame, g.posterior, false};
          per_chunk[c].push_back(std::move(w));
        }
        std::lock_guard<std::mutex> lock(mu);
        prog.step(int64_t(std::lround(s.seconds(kRate) * 10)));
      }
    } catch (...) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
      }
      jobs.stop();  // the other workers stop too
    }
  };
  const int n_threads = decoder_threads(o, chunks.size());
  std::vector<std::thread> pool;
  for (int i = 1; i < n_threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  prog.finish();

  double conf_sum = 0;
  int64_t n_dropped = 0;
  for (auto& c : per_chunk)
    for (auto& w : c) {
      if (w.confidence >= 0 && w.confidence < o.min_confidence) {
        ++n_dropped;
        continue;
      }
      conf_sum += std::max(0.0, w.confidence);
      tr.words.push_back(std::move(w));
    }
  if (!tr.words.empty()) tr.mean_confidence = conf_sum / double(tr.words.size());
  if (tr.words.empty())
    tr.warnings.push_back(n_dropped ? "no word was recognized with confidence >= min_confidence"
                                    : "no words recognized in " + fmt("%.1f", tr.speech_seconds) + " s of sound");
  else if (tr.mean_confidence < o.warn_confidence)
    tr.warnings.push_back("the recognized words are uncertain (mean confidence " + fmt("%.2f", tr.mean_confidence) +
                          "): the audio may be music, noise or not English speech; check them, or use --asr off");
  if (n_dropped) tr.warnings.push_back(std::to_string(n_dropped) + " words below min_confidence were dropped");
  tr.compute_seconds = now_s() - t0;
  return tr;
}
}  // namespace

Transcript recognize(const std::vector<float>& x, const AsrOptions& o, bool progress) {
  o.validate();
  check_audio(x, o);
  const double t0 = now_s();
  return recognize_chunks(speech_in_memory(x, o), o, progress, t0);
}

Transcript recognize_stream(const std::function<SampleSource()>& open, const AsrOptions& o, bool progress) {
  o.validate();
  const double t0 = now_s();
  return recognize_chunks(speech_from_stream(open, o), o, progress, t0);
}

// ------------------------------------------------------------------------------------------ alignment

namespace {

struct Piece {
  int64_t begin = 0, end = 0;  // samples
  size_t first = 0, last = 0;  // tokens [first, last)
};

// Cuts the (audio, transcript) pair into pieces at places where the recognizer and the transcript agree
// on two consecutive words: between them (in the pause if there is one). Pieces are about
// o.align_segment_s long; a stretch without agreement longer than o.align_max_segment_s is split evenly.
std::vector<Piece> cut_pieces(const std::vector<TimedWord>& hyp, const WordErrors& m, size_t n_tokens, int64_t total,
                              const AsrOptions& o) {
  struct Cut {
    int64_t at;       // sample
    size_t token;     // first token after the cut
    double pause;     // seconds of silence at the cut (0 = word boundary)
    bool solid;       // four agreeing words in a row around it, or a pause
  };
  std::vector<Cut> cuts;
  const auto& mt = m.matches;
  for (size_t p = 0; p + 1 < mt.size(); ++p) {
    const auto [r0, h0] = mt[p];
    const auto [r1, h1] = mt[p + 1];
    if (r1 != r0 + 1 || h1 != h0 + 1) continue;
    const TimedWord& a = hyp[size_t(h0)];
    const TimedWord& b = hyp[size_t(h1)];
    const double pause = std::max(0.0, b.start - a.end);
    const bool run = p > 0 && p + 2 < mt.size() && mt[p - 1].first + 1 == r0 && mt[p - 1].second + 1 == h0 &&
                     mt[p + 2].first == r1 + 1 && mt[p + 2].second == h1 + 1;
    cuts.push_back({int64_t(std::lround(0.5 * (a.end + std::max(a.end, b.start)) * kRate)), size_t(r1), pause,
                    run || pause >= 0.1});
  }
  std::vector<Piece> pieces;
  Piece cur{0, 0, 0, 0};
  const int64_t target = int64_t(o.align_segment_s * kRate);
  auto close = [&](int64_t at, size_t token) {
    cur.end = at;
    cur.last = token;
    pieces.push_back(cur);
    cur = {at, 0, token, 0};
  };
  // Greedy: among the solid cuts in [start + target/2, start + target], the one with the longest pause;
  // past the target, the first solid cut.
  const Cut* best = nullptr;
  for (const Cut& c : cuts) {
    if (!c.solid || c.token <= cur.first) continue;
    const int64_t len = c.at - cur.begin;
    if (len < target / 2) continue;
    if (len <= target) {
      if (!best || c.pause > best->pause) best = &c;
      continue;
    }
    const Cut& pick = best ? *best : c;
    close(pick.at, pick.token);
    best = nullptr;
    if (&pick != &c && c.at - cur.begin >= target / 2 && c.token > cur.first) best = &c;
  }
  close(total, n_tokens);
  // Split stretches without agreement evenly (time and words in proportion).
  std::vector<Piece> out;
  const int64_t max_len = int64_t(o.align_max_segment_s * kRate);
  for (const Piece& p : pieces) {
    const int64_t k = std::max<int64_t>(1, (p.end - p.begin + max_len - 1) / max_len);
    for (int64_t q = 0; q < k; ++q) {
      Piece s;
      s.begin = p.begin + (p.end - p.begin) * q / k;
      s.end = p.begin + (p.end - p.begin) * (q + 1) / k;
      s.first = p.first + (p.last - p.first) * size_t(q) / size_t(k);
      s.last = p.first + (p.last - p.first) * size_t(q + 1) / size_t(k);
      out.push_back(s);
    }
  }
  return out;
}

}  // namespace

namespace {
Transcript align_speech(const SpeechInput& in, const std::vector<std::string>& tokens, const AsrOptions& o,
                        bool progress, const Transcript* recognized, double t0) {
  Transcript tr;
  tr.source = "aligned";
  tr.audio_seconds = double(in.n) / kRate;
  tr.n_tokens = int64_t(tokens.size());
  if (tokens.empty()) {
    tr.warnings.push_back("the transcript has no words: nothing to align");
    tr.compute_seconds = now_s() - t0;
    return tr;
  }
  // Physically impossible density: refuse before any work (bounds time and memory for any transcript).
  const double max_words = o.max_words_per_second * tr.audio_seconds + 10;
  require(double(tokens.size()) <= max_words, "transcript",
          std::to_string(tokens.size()) + " words for " + fmt("%.1f", tr.audio_seconds) + " s of audio is more than " +
              fmt("%.0f", o.max_words_per_second) + " words per second: not a transcript of this speech");
  const size_t n = tokens.size();
  tr.words.resize(n);
  for (size_t i = 0; i < n; ++i) tr.words[i].word = tokens[i];

  const int64_t total = in.n;
  const std::vector<Span>& speech = in.chunks;
  // 1. What the recognizer hears, and where it agrees with the transcript.
  const Transcript heard = recognized ? *recognized : recognize_chunks(in, o, progress, now_s());
  std::vector<std::string> ref, hyp;
  for (const auto& w : tokens) ref.push_back(normalize_word(w));
  for (const auto& w : heard.words) hyp.push_back(normalize_word(w.word));
  const WordErrors agree = word_errors(ref, hyp);
  tr.heard = double(agree.matches.size()) / double(n);

  // 2. Pronunciations (dictionary, then espeak-ng) under unique labels "_w<index>". Without any speech
  // there is nothing to align to (a grammar forced through silence places words anywhere).
  std::vector<Piece> pieces;
  if (!speech.empty()) pieces = cut_pieces(heard.words, agree, n, total, o);
  std::vector<std::vector<std::string>> prons(n);
  int64_t n_unpronounceable = 0;
  {
    SphinxDecoder dict(o, /*with_lm=*/false);
    for (size_t i = 0; i < n; ++i) {
      prons[i] = pronounce(dict, tokens[i], o.g2p);
      if (prons[i].empty()) ++n_unpronounceable;
    }
  }

  // 3. Each piece: a linear grammar of its words (any word may be skipped at a small cost) must be
  // followed to its end; when the search loses it, the piece may end early instead.
  std::vector<char> placed(n, 0);
  JobQueue jobs(pieces.size(), [&](size_t q) {
    return pieces[q].end > pieces[q].begin ? in.read(pieces[q].begin, pieces[q].end) : std::vector<int16_t>();
  });
  std::mutex mu;
  std::exception_ptr error;
  Progress prog("align words", int64_t(std::lround(tr.audio_seconds * 10)), progress);
  int64_t n_too_dense = 0, n_strict = 0;  // n_strict: words in pieces whose whole grammar fit the speech
  auto worker = [&] {
    try {
      SphinxDecoder dec(o, /*with_lm=*/false);
      size_t q;
      std::vector<int16_t> pcm;
      while (jobs.take(&q, &pcm)) {
        const Piece& p = pieces[q];
        std::vector<std::string> labels;
        for (size_t i = p.first; i < p.last; ++i) {
          if (prons[i].empty()) continue;
          const std::string l = "_w" + std::to_string(i);
          bool ok = true;
          for (size_t k = 0; k < prons[i].size() && ok; ++k)
            ok = dec.add_word(k == 0 ? l : l + "(" + std::to_string(k + 1) + ")", prons[i][k]) || k > 0;
          if (ok) labels.push_back(l);
        }
        const double secs = double(p.end - p.begin) / kRate;
        const bool dense = double(labels.size()) > secs * o.max_words_per_second + 4;
        if (!labels.empty() && !dense && p.end > p.begin) {
          std::vector<SphinxSegment> segs = dec.align(pcm.data(), pcm.size(), labels, o.skip_prob, false);
          const bool strict = !segs.empty();
          if (!strict) segs = dec.align(pcm.data(), pcm.size(), labels, o.skip_prob, true);
          const double off = double(p.begin) / kRate;
          std::lock_guard<std::mutex> lock(mu);
          if (strict) n_strict += int64_t(labels.size());
          for (const SphinxSegment& g : segs) {
            if (g.filler || g.word.compare(0, 2, "_w") != 0) continue;
            const size_t k = size_t(std::strtoull(g.word.c_str() + 2, nullptr, 10));
            if (k < p.first || k >= p.last) continue;
            const double a = off + g.start_frame * kFrame, b = off + (g.end_frame + 1) * kFrame;
            // A word put where there is no sound at all is not placed (the early-ending grammar can do that).
            bool in_speech = false;
            for (const Span& sp : speech) in_speech |= a * kRate < double(sp.end) && b * kRate > double(sp.begin);
            if (!in_speech) continue;
            tr.words[k].start = a;
            tr.words[k].end = b;
            placed[k] = 1;
          }
        }
        std::lock_guard<std::mutex> lock(mu);
        if (dense) n_too_dense += int64_t(labels.size());
        prog.step(int64_t(std::lround(secs * 10)));
      }
    } catch (...) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
      }
      jobs.stop();
    }
  };
  const int n_threads = decoder_threads(o, pieces.size());
  std::vector<std::thread> pool;
  for (int i = 1; i < n_threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  prog.finish();

  // 4. Unplaced words between their neighbours; leading/trailing ones into the detected speech.
  int64_t n_placed = 0;
  for (char p : placed) n_placed += p;
  tr.n_interpolated = int64_t(n) - n_placed;
  const double s0 = speech.empty() ? 0.0 : double(speech.front().begin) / kRate;
  const double s1 = speech.empty() ? tr.audio_seconds : double(speech.back().end) / kRate;
  interpolate(tr.words, placed, s0, s1);

  if (n_placed == 0)
    tr.warnings.push_back("none of the " + std::to_string(n) + " transcript words could be placed in the audio" +
                          (speech.empty() ? " (no speech found)" : "") + ": all times are interpolated");
  else if (tr.n_interpolated > 0)
    tr.warnings.push_back(std::to_string(tr.n_interpolated) + " of " + std::to_string(n) +
                          " transcript words could not be placed" +
                          (n_unpronounceable ? " (" + std::to_string(n_unpronounceable) + " without a pronunciation)" : "") +
                          (n_too_dense ? " (" + std::to_string(n_too_dense) + " too many for their stretch of audio)" : "") +
                          ": their times are interpolated between their neighbours (flagged \"interpolated\")");
  // Two signs of a wrong transcript: its words do not fit the speech (the aligner had to give up on most
  // of them), or a recognizer that is sure of what it hears hears little of them. Speech the recognizer
  // itself finds hard (accents, synthetic voices) has a low `heard` even with the right transcript.
  const bool does_not_fit = double(n_strict) < 0.5 * double(n);
  const bool not_heard = tr.heard < o.warn_match && heard.mean_confidence >= o.warn_confidence;
  if (!speech.empty() && (does_not_fit || not_heard))
    tr.warnings.push_back("the transcript does not seem to match the speech: the recognizer heard only " +
                          fmt("%.0f", 100 * tr.heard) + "% of its words; check that it is the right transcript");
  tr.compute_seconds = now_s() - t0;
  return tr;
}
}  // namespace

Transcript align(const std::vector<float>& x, const std::vector<std::string>& tokens, const AsrOptions& o,
                 bool progress, const Transcript* recognized) {
  o.validate();
  check_audio(x, o);
  const double t0 = now_s();
  return align_speech(speech_in_memory(x, o), tokens, o, progress, recognized, t0);
}

Transcript align_stream(const std::function<SampleSource()>& open, const std::vector<std::string>& tokens,
                        const AsrOptions& o, bool progress) {
  o.validate();
  const double t0 = now_s();
  return align_speech(speech_from_stream(open, o), tokens, o, progress, nullptr, t0);
}

}  // namespace ha2g::asr
