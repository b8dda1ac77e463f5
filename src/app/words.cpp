// Word resolution for requests (see words.h).
#include "app/words.h"

#include <filesystem>

#include "common/error.h"

namespace ha2g {

nlohmann::json ResolvedWords::info() const {
  nlohmann::json j{{"source", source}, {"n_words", words.size()}, {"warnings", warnings}};
  if (!file.empty()) j["file"] = file;
  if (source == "aligned" || source == "asr") {
    const nlohmann::json t = transcript.info();  // iterated below: must outlive the loop
    for (const auto& [k, v] : t.items())
      if (k != "source" && k != "warnings" && k != "n_words") j[k] = v;
  }
  return j;
}

namespace {
// The speech to recognize or align to: samples in memory, or a file read as a stream (recognition only).
struct WordsSpeech {
  const std::vector<float>* samples = nullptr;
  const std::function<SampleSource()>* open = nullptr;
};

ResolvedWords resolve(const WordsSpeech& speech, const WordsRequest& r) {
  const bool timed = !r.words_file.empty() || !r.words_text.empty();
  require(!timed || r.transcript.empty(), "--transcript",
          "give either word timings (--words) or a transcript to align (--transcript), not both");
  require(r.words_file.empty() || r.words_text.empty(), "--words", "word timings given twice (a file and a text)");
  ResolvedWords w;
  if (timed) {
    w.source = "given";
    w.file = r.words_file.empty() ? r.words_name : r.words_file;
    w.words = r.words_file.empty() ? parse_words(r.words_text, r.words_name) : load_words(r.words_file);
    return w;
  }
  if (!r.transcript.empty()) {
    std::string text = r.transcript;
    if (!r.transcript_is_text) {
      std::error_code ec;
      if (std::filesystem::is_regular_file(r.transcript, ec)) w.file = r.transcript;
      text = asr::read_transcript(r.transcript);
    }
    w.source = "aligned";
    const std::vector<std::string> tokens = asr::transcript_tokens(text);
    w.transcript = speech.samples ? asr::align(*speech.samples, tokens, r.asr_options, r.progress)
                                  : asr::align_stream(*speech.open, tokens, r.asr_options, r.progress);
  } else if (r.asr) {
    w.source = "asr";
    w.transcript = speech.samples ? asr::recognize(*speech.samples, r.asr_options, r.progress)
                                  : asr::recognize_stream(*speech.open, r.asr_options, r.progress);
  } else {
    return w;
  }
  w.words = w.transcript.model_words();
  w.warnings = w.transcript.warnings;
  return w;
}
}  // namespace

ResolvedWords resolve_words(const std::vector<float>& samples_16k, const WordsRequest& r) {
  WordsSpeech s;
  s.samples = &samples_16k;
  return resolve(s, r);
}

ResolvedWords resolve_words_streamed(const std::function<SampleSource()>& open, const WordsRequest& r) {
  WordsSpeech s;
  s.open = &open;
  return resolve(s, r);
}

ResolvedWords known_words(const std::vector<Word>& words, const std::string& source) {
  ResolvedWords w;
  w.source = source;
  for (const Word& x : words) {
    Word n = x;
    n.word = normalize_word(x.word);
    if (!n.word.empty()) w.words.push_back(std::move(n));
  }
  return w;
}

std::string write_words_json(const std::string& out_dir, const ResolvedWords& w) {
  const std::string path = (std::filesystem::path(out_dir) / "words.json").string();
  WordWriteOptions o;
  o.format = WordFormat::kJson;
  o.meta = w.info();
  if (w.source == "aligned" || w.source == "asr") {
    std::vector<Word> as_written;
    for (const auto& t : w.transcript.words) as_written.push_back({t.word, t.start, t.end});
    o.extra = w.transcript.extras();
    write_words(path, as_written, o);
  } else {
    write_words(path, w.words, o);
  }
  return path;
}

}  // namespace ha2g
