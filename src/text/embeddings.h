// Word embeddings for the text encoder (DESIGN §5): fastText `.vec` text files → the vocabulary's
// (n_words, dim) matrix; rows without a vector get the published random init N(0, 1/sqrt(dim)).
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "text/vocab.h"

namespace ha2g {

struct EmbeddingReport {
  bool from_file = false;     // a .vec file was read
  int64_t file_words = 0;     // rows in the file
  int64_t found = 0;          // vocabulary words that got a file vector
  int64_t random = 0;         // rows left at the random init (specials included)
  std::string summary() const;  // one line for logs
};

// (vocab.size(), dim) float32 rows ~ N(0, 1/sqrt(dim)), from a generator seeded with `seed`.
torch::Tensor random_word_embeddings(const Vocab& vocab, int64_t dim = 300, uint64_t seed = 0);

// Reads a fastText `.vec` file ("N D" header, then N lines "word v_1 … v_D"): every row is validated
// (count, numbers, finiteness, D == dim); vocabulary words are looked up exactly (the dataset's words are
// already lower-cased). Unmatched rows keep the random init. Errors name the file and line.
// `path` empty → random init only (the report says so). A `.bin` (fastText binary model) is refused with
// a message: this build reads `.vec` only.
torch::Tensor load_word_embeddings(const std::string& path, const Vocab& vocab, int64_t dim = 300,
                                   uint64_t seed = 0, EmbeddingReport* report = nullptr);

}  // namespace ha2g
