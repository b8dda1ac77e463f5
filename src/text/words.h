// Word timings: Praat TextGrid (long/short text), JSON and TSV readers and writers, the dataset's word normalisation,
// and the per-frame word slots of the text encoder input (DESIGN §5).
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace ha2g {

struct Word {
  std::string word;
  double start = 0, end = 0;  // seconds
};

enum class WordFormat { kAuto, kTextGrid, kJson, kTsv };

struct WordReadOptions {
  WordFormat format = WordFormat::kAuto;  // auto: by extension (.TextGrid/.json/.tsv/.txt), else by content
  std::string tier;                       // TextGrid tier; empty: "words", then "word", then the first interval tier
  bool normalize = true;                  // normalize_word() on every entry; entries that become empty are dropped
};

// Loads word timings. Empty intervals, silence markers ("sil", "sp", "spn", "<...>") and words that
// normalise to nothing are skipped; the result is validated (validate_words). Error naming the file.
std::vector<Word> load_words(const std::string& path, const WordReadOptions& o = {});
// Parses a file image held in memory (`source` names it in errors).
std::vector<Word> parse_words(const std::string& text, const std::string& source, const WordReadOptions& o = {});
std::vector<Word> parse_textgrid(const std::string& text, const std::string& source, const std::string& tier = "");
std::vector<Word> parse_words_json(const std::string& text, const std::string& source);
std::vector<Word> parse_words_tsv(const std::string& text, const std::string& source);

struct WordWriteOptions {
  WordFormat format = WordFormat::kAuto;  // auto: by extension (.TextGrid, .tsv/.txt, else JSON)
  nlohmann::json extra;                   // optional: one object per word, its fields written too (JSON keys, TSV columns)
  nlohmann::json meta;                    // optional: top-level fields of the JSON object
  double duration = 0;                    // audio length: the TextGrid's xmax (at least the last word's end)
};

// A word list as text in one of the formats load_words reads back: JSON {"words": [{"word", "start",
// "end", ...}], ...meta}, TSV with a header (start, end, word, extra columns), or a long-text TextGrid
// (tier "words", gaps as empty intervals). Times in seconds with millisecond precision.
std::string format_words(const std::vector<Word>& words, const WordWriteOptions& o);
// Same, written atomically to `path` (format from the extension unless given).
void write_words(const std::string& path, const std::vector<Word>& words, WordWriteOptions o = {});

// The published preprocessing's normalize_string: lower-case, accents folded to ASCII, apostrophes removed,
// ",.!?" kept as separate tokens, every other non-letter run becomes one space, trimmed.
std::string normalize_string(const std::string& s);
// A single word: normalize_string with the kept punctuation removed too ("Hello," → "hello", "don't" → "dont").
std::string normalize_word(const std::string& s);

// Throws Error(source, ...) unless every time is finite, start <= end and starts are non-decreasing.
void validate_words(const std::vector<Word>& words, const std::string& source);

// The words on a clock starting `t0` seconds later (a window of the speech from t0 on): times minus t0,
// words that end by t0 dropped, a start before t0 moved to 0.
std::vector<Word> shift_words(const std::vector<Word>& words, double t0);

// Whether `w` overlaps the window [t0, t_end) (the published get_words_in_time_range on sorted words).
inline bool word_in_window(const Word& w, double t0, double t_end) { return w.end > t0 && w.start < t_end; }

// Word slots for `n_frames` frames starting at t0 (DESIGN §5): PAD (0) everywhere, then for each word
// overlapping [t0, t_end) in order, slot max(0, floor((start − t0) / frame_duration)) gets index_of(word)
// when it is < n_frames (later words overwrite earlier ones). All arithmetic in double.
std::vector<int64_t> frame_word_slots(const std::vector<Word>& words,
                                      const std::function<int64_t(const std::string&)>& index_of, double t0,
                                      double t_end, int64_t n_frames, double frame_duration);

}  // namespace ha2g
