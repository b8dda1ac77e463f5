// Word-sequence alignment (Levenshtein): the word error rate of a recognition, and the words a
// recognizer and a transcript agree on (the anchors of forced alignment).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace ha2g::asr {

struct WordErrors {
  int64_t ref = 0, hyp = 0;  // words in each sequence
  int64_t substitutions = 0, deletions = 0, insertions = 0;
  std::vector<std::pair<int64_t, int64_t>> matches;  // (ref index, hyp index) of equal words, in order
  double wer() const { return ref > 0 ? double(substitutions + deletions + insertions) / double(ref) : 0.0; }
};

// Aligns `hyp` to `ref` (words compared as given: normalise both first) with least edits, preferring
// matches among equal-cost paths. Exact for inputs up to a few thousand words; longer ones are aligned
// within a diagonal band (memory stays under ~50 MB).
WordErrors word_errors(const std::vector<std::string>& ref, const std::vector<std::string>& hyp);

}  // namespace ha2g::asr
