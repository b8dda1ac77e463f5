// The words of a generate / say / serve request, resolved in one place: word timings given as a file,
// a transcript aligned to the speech, speech recognition, or none.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "asr/options.h"
#include "asr/transcribe.h"
#include "text/words.h"

namespace ha2g {

struct WordsRequest {
  std::string words_file;   // word timings (TextGrid / JSON / TSV), used as given
  std::string words_text;   // ...or their content (an upload); `words_name` names it in messages
  std::string words_name = "words";
  std::string transcript;   // the text, or a file holding it: aligned to the audio
  bool transcript_is_text = false;  // true: `transcript` is the text itself, never a path (servers)
  bool asr = true;          // neither given: recognize the speech; false = no words (PAD only)
  asr::AsrOptions asr_options;
  bool progress = true;
};

struct ResolvedWords {
  std::string source = "none";  // "given" | "aligned" | "asr" | "tts" | "none"
  std::string file;             // the words file or transcript file, when one was given
  std::vector<Word> words;      // normalized words with times: what the model sees
  asr::Transcript transcript;   // aligned / asr: the words as written or recognized, confidences, flags
  std::vector<std::string> warnings;  // one line each (also in info())
  // {"source", "file", "n_words", "warnings", ...the aligner/recognizer summary}: gestures.json
  // settings.words and the header of words.json.
  nlohmann::json info() const;
};

// words_file / words_text → given; else transcript → aligned; else asr → recognized; else none. Error
// when both word timings and a transcript are given, and on any bad input (one line).
ResolvedWords resolve_words(const std::vector<float>& samples_16k, const WordsRequest& r);
// The same for speech read from `open()` (a new reader from the start at each call; recognition and
// alignment read it several times: asr::recognize_stream, asr::align_stream) instead of samples in memory.
ResolvedWords resolve_words_streamed(const std::function<SampleSource()>& open, const WordsRequest& r);

// Words known already (espeak-ng's word events for `say`): normalized, tagged with `source`.
ResolvedWords known_words(const std::vector<Word>& words, const std::string& source);

// Writes <out_dir>/words.json (atomically): the words used, with their source, and for aligned and
// recognized words the spelling as written or heard, confidences and "interpolated" flags. Returns the path.
std::string write_words_json(const std::string& out_dir, const ResolvedWords& w);

}  // namespace ha2g
