// Offline text-to-speech with word timings (espeak-ng), for demos and synthetic data: text → 16 kHz speech.
#pragma once
#include <string>
#include <vector>

#include "text/words.h"

namespace ha2g {

struct SpeechOptions {
  std::string voice = "en-us";  // espeak-ng voice name ("en-us", "en", "de", ...)
  int rate_wpm = 160;           // words per minute (80–450)
  int pitch = 50;               // 0–100
  int pitch_range = 50;         // 0–100
  double word_gap_s = 0;        // extra pause between words (espeak's unit is 10 ms)
};

struct Speech {
  std::vector<float> samples;  // mono float32
  int sample_rate = 16000;
  std::vector<Word> words;     // the words of the input text (as written) with start/end in seconds
  double duration_s() const { return sample_rate > 0 ? double(samples.size()) / sample_rate : 0.0; }
};

// Synthesizes `text` in memory and resamples espeak's 22050 Hz output to `sample_rate` (resampy 0.2.2
// kaiser_best, as librosa would load it). Word start = espeak's word event; end = the next word's start,
// or the end of voiced audio for the last word. Serialised internally (espeak-ng is not thread-safe).
// Error when espeak-ng or the voice is unavailable, or the text yields no audio.
Speech speak(const std::string& text, const SpeechOptions& o = {}, int sample_rate = 16000);

// The phonemes espeak-ng would speak for `text` with `voice`, in IPA: one list per spoken word, one
// phoneme per element, stress marks kept ("hello" → {{"h", "ə", "l", "ˈoʊ"}}; "1990" gives several words).
// Error when espeak-ng or the voice is unavailable.
std::vector<std::vector<std::string>> phonemize(const std::string& text, const std::string& voice = "en-us");

}  // namespace ha2g
