// Settings of speech recognition and forced alignment (one field list: YAML, JSON and --help all use it).
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ha2g::asr {

// X(type, name, default, help). Types: std::string, int64_t, double, bool.
// Decoder values are pocketsphinx's own defaults unless the help says otherwise; the segmentation and
// alignment values were tuned on the BEAT2 speech of ../shared (docs/asr.md gives the measurements).
#define HA2G_ASR_FIELDS(X)                                                                                   \
  X(std::string, model_dir, "",                                                                              \
    "pocketsphinx model folder (en-us/, en-us.lm.bin, cmudict-en-us.dict); empty = $HA2G_ASR_MODEL or "      \
    "/usr/share/pocketsphinx/model/en-us")                                                                   \
  X(std::string, hmm, "", "acoustic model folder; empty = <model_dir>/en-us")                                \
  X(std::string, lm, "", "n-gram language model (.lm.bin / ARPA); empty = <model_dir>/en-us.lm.bin")         \
  X(std::string, dict, "", "pronunciation dictionary; empty = <model_dir>/cmudict-en-us.dict")               \
  X(double, beam, 1e-48, "Viterbi beam (smaller = wider, slower)")                                           \
  X(double, wbeam, 7e-29, "word-exit beam")                                                                  \
  X(int64_t, maxhmmpf, 30000, "most active HMMs per frame (-1 = no limit)")                                  \
  X(double, lw, 6.5, "language-model weight")                                                                \
  X(double, wip, 0.65, "word insertion penalty")                                                             \
  X(bool, fwdflat, true, "second (flat-lexicon) search pass: slower, slightly more accurate")                \
  X(int64_t, threads, 0, "decoders run in parallel over speech chunks (0 = all cores, at most 4)")           \
  X(double, vad_threshold_db, 12.0, "speech = frame energy above the noise floor by this many dB")           \
  X(double, vad_floor_dbfs, -60.0, "frames quieter than this (dB full scale) are never speech")              \
  X(double, min_speech_s, 0.1, "shorter bursts of energy are not speech")                                    \
  X(double, min_pause_s, 0.3, "shorter pauses do not split speech")                                          \
  X(double, pad_s, 0.25, "silence kept around each speech region")                                           \
  X(double, max_chunk_s, 20.0, "longest stretch decoded at once (bounds memory; cut at the quietest frame)") \
  X(double, min_confidence, 0.0, "recognized words with a lower posterior are dropped (0 = keep all)")       \
  X(double, warn_confidence, 0.35, "warn when the mean word posterior of a recognition is lower")            \
  X(double, align_segment_s, 15.0,                                                                           \
    "alignment: target length of the pieces aligned at once, cut where recognizer and transcript agree")    \
  X(double, align_max_segment_s, 120.0,                                                                      \
    "alignment: longer stretches without agreement are split evenly (bounds memory and time)")              \
  X(double, skip_prob, 1e-20, "alignment: probability of skipping a transcript word (unspoken words)")       \
  X(double, max_words_per_second, 8.0, "transcripts denser than this for the audio are refused")             \
  X(double, warn_match, 0.3, "warn when fewer of the transcript's words were recognized or placed")          \
  X(bool, g2p, true, "pronounce words missing from the dictionary with espeak-ng (else: not placed)")        \
  X(int64_t, max_audio_s, 4 * 3600, "longer audio is refused")

struct AsrOptions {
#define HA2G_X_ASR(type, name, def, help) type name = def;
  HA2G_ASR_FIELDS(HA2G_X_ASR)
#undef HA2G_X_ASR

  // Resolved model paths (model_dir / $HA2G_ASR_MODEL / the Debian path); Error naming the missing one.
  std::string hmm_path() const;
  std::string lm_path() const;
  std::string dict_path() const;
  // Error (naming `where`) on values out of range.
  void validate(const std::string& where = "asr") const;
};

// YAML mapping of the fields above (unknown keys are errors naming the file and line).
AsrOptions load_asr_options(const std::string& path);
// Applies "key=value" (from --asr-set); Error naming `where` on an unknown key or a bad value.
void apply_asr_override(AsrOptions& o, const std::string& key_value, const std::string& where);
nlohmann::json asr_options_to_json(const AsrOptions& o);
// One line per field for --help: "  name (default): help".
std::string asr_options_help();

}  // namespace ha2g::asr
