// A pocketsphinx decoder (libpocketsphinx, CMU Sphinx 5prealpha as Debian ships it) behind a small C++
// interface: n-gram recognition of one chunk, and forced alignment of a word sequence (a linear FSG
// with optional word skips). Internal to asr/.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "asr/options.h"

namespace ha2g::asr {

struct SphinxSegment {
  std::string word;          // dictionary word without the "(2)" variant suffix
  int start_frame = 0;       // 10 ms frames from the start of the decoded samples
  int end_frame = 0;         // inclusive
  double posterior = -1;     // word posterior from the lattice (recognition only), −1 when unknown
  bool filler = false;       // silence and noise words (<s>, <sil>, [NOISE], ...)
};

class SphinxDecoder {
 public:
  // `with_lm`: load the n-gram language model (recognition); without it the decoder only aligns and
  // starts faster. Error naming the missing model file, or when pocketsphinx fails to start.
  SphinxDecoder(const AsrOptions& o, bool with_lm);
  ~SphinxDecoder();
  SphinxDecoder(const SphinxDecoder&) = delete;
  SphinxDecoder& operator=(const SphinxDecoder&) = delete;

  // Every dictionary pronunciation of `word` (as ARPAbet phone strings "HH AH L OW"), first = main one.
  std::vector<std::string> pronunciations(const std::string& word) const;
  // Adds a word with its pronunciation; false when a phone is unknown to the acoustic model.
  bool add_word(const std::string& word, const std::string& phones);

  // Recognition of one utterance (16 kHz int16).
  std::vector<SphinxSegment> recognize(const int16_t* pcm, size_t n);
  // Forced alignment of `labels` (dictionary words, in order) to one utterance. Each label may be skipped
  // with probability `skip_prob`; `may_end_early` lets the utterance end after any label (a window of
  // longer speech). Returns the labels placed, in order, plus fillers.
  std::vector<SphinxSegment> align(const int16_t* pcm, size_t n, const std::vector<std::string>& labels,
                                   double skip_prob, bool may_end_early);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// 16-bit PCM for pocketsphinx from float samples in [-1, 1] (clipped).
std::vector<int16_t> to_pcm16(const float* x, int64_t n);

}  // namespace ha2g::asr
