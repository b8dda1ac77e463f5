// Words with times from speech alone: offline recognition (pocketsphinx, en-us) and forced alignment of
// a known transcript. Bounded in time and memory for any input; problems are warnings, not crashes.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "asr/options.h"
#include "audio/features.h"
#include "text/words.h"

namespace ha2g::asr {

struct TimedWord {
  std::string word;           // as recognized (dictionary spelling, "don't") or as written in the transcript
  double start = 0, end = 0;  // seconds
  double confidence = -1;     // recognition: the word's lattice posterior in [0, 1]; −1 = not computed
  bool interpolated = false;  // alignment could not place it: times interpolated between its neighbours
};

struct Transcript {
  std::string source;                 // "asr" (recognized) or "aligned" (transcript aligned)
  std::vector<TimedWord> words;
  std::vector<std::string> warnings;  // one line each, for the user
  double audio_seconds = 0;           // input length
  double speech_seconds = 0;          // what the speech detector kept (recognition)
  double compute_seconds = 0;         // wall time
  int64_t n_tokens = 0;               // alignment: words in the transcript
  int64_t n_interpolated = 0;         // alignment: words not placed by the aligner
  double heard = -1;                  // alignment check: share of transcript words the recognizer also heard
  double mean_confidence = -1;        // recognition: mean posterior of the kept words

  // Summary for words.json and gestures.json: source, counts, times, warnings.
  nlohmann::json info() const;
  // Words for the model and the word readers: normalize_word() applied, words that normalise to nothing
  // dropped, times kept.
  std::vector<Word> model_words() const;
  // format_words() extras: {"confidence": …} / {"interpolated": true} per word.
  nlohmann::json extras() const;
};

// The words of a transcript as spoken: runs of letters, digits, apostrophes and non-ASCII letters;
// everything else separates ("well-known" → "well", "known"; "it's" stays one word).
std::vector<std::string> transcript_tokens(const std::string& text);
// A transcript argument: the contents of the file when `text_or_file` names one (64 MB at most), the text
// itself otherwise. Error when it looks like a file name ("x.txt") that does not exist.
std::string read_transcript(const std::string& text_or_file);

// Recognizes 16 kHz mono speech. Silence gives no words and a warning; uncertain output (music, noise,
// another language) gives a warning.
Transcript recognize(const std::vector<float>& samples_16k, const AsrOptions& o, bool progress = false);
// The same from speech read twice from `open()` (each call a new reader from the start, e.g. of a file): the
// first reading keeps only the energy track (one float per 10 ms), the second hands each speech chunk to the
// decoders as they need it, so memory holds a few chunks, never the signal (230 MB per hour). The same
// words as recognize() on all the samples.
Transcript recognize_stream(const std::function<SampleSource()>& open, const AsrOptions& o, bool progress = false);

// Aligns `tokens` to 16 kHz mono speech. Every token gets a time: those the aligner cannot place are
// interpolated and flagged. Error (one line) when the transcript is far too long for the audio
// (o.max_words_per_second); warnings for an empty transcript, unplaced words, and (o.check_transcript) a
// transcript the recognizer does not hear.
// `recognized`: the recognition of the same samples when the caller has it already (its anchors are
// reused, and its time is not counted again).
Transcript align(const std::vector<float>& samples_16k, const std::vector<std::string>& tokens, const AsrOptions& o,
                 bool progress = false, const Transcript* recognized = nullptr);
// The same from speech read from `open()` (a first reading for the energies, then the recognition's
// chunks and the alignment's pieces in order): align()'s result on all the samples, with bounded memory.
Transcript align_stream(const std::function<SampleSource()>& open, const std::vector<std::string>& tokens,
                        const AsrOptions& o, bool progress = false);

}  // namespace ha2g::asr
