// fastText .vec reader and the published random embedding init (see embeddings.h).
#include "text/embeddings.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "common/error.h"

namespace ha2g {

std::string EmbeddingReport::summary() const {
  if (!from_file)
    return "word embeddings: no vector file given, all " + std::to_string(random) +
           " rows initialised randomly N(0, 1/sqrt(dim))";
  return "word embeddings: " + std::to_string(found) + " words from the file (" + std::to_string(file_words) +
         " rows), " + std::to_string(random) + " rows initialised randomly";
}

torch::Tensor random_word_embeddings(const Vocab& vocab, int64_t dim, uint64_t seed) {
  require(dim > 0 && dim <= 100000, "embeddings", "bad embedding size " + std::to_string(dim));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  auto w = torch::empty({vocab.size(), dim}, torch::kFloat64);
  w.normal_(0.0, 1.0 / std::sqrt(double(dim)), gen);
  return w.to(torch::kFloat32);
}

torch::Tensor load_word_embeddings(const std::string& path, const Vocab& vocab, int64_t dim, uint64_t seed,
                                   EmbeddingReport* report) {
  auto w = random_word_embeddings(vocab, dim, seed);
  EmbeddingReport rep;
  rep.random = vocab.size();
  if (path.empty()) {
    if (report) *report = rep;
    return w;
  }
  std::ifstream in(path, std::ios::binary);
  require(bool(in), path, std::string("cannot open: ") + std::strerror(errno));
  // fastText .bin files start with the magic 793712314 (little-endian int32).
  char magic[4] = {0, 0, 0, 0};
  in.read(magic, 4);
  require(!(uint8_t(magic[0]) == 0xBA && uint8_t(magic[1]) == 0x16 && uint8_t(magic[2]) == 0x4F &&
            uint8_t(magic[3]) == 0x2F),
          path, "this is a fastText .bin model; this build reads .vec text files only (export one with fastText's print-word-vectors or use the published crawl-300d-2M-subword.vec)");
  in.clear();
  in.seekg(0);
  std::string line;
  require(bool(std::getline(in, line)), path, "empty file (expected the '.vec' header \"N D\")");
  int64_t n = 0, d = 0;
  {
    char* end = nullptr;
    const char* s = line.c_str();
    errno = 0;
    long long a = std::strtoll(s, &end, 10);
    require(end != s && errno == 0, path, "line 1: header must be \"<rows> <dim>\"");
    const char* s2 = end;
    long long b = std::strtoll(s2, &end, 10);
    require(end != s2 && errno == 0, path, "line 1: header must be \"<rows> <dim>\"");
    while (*end == ' ' || *end == '\r' || *end == '\t') ++end;
    require(*end == '\0', path, "line 1: header must be \"<rows> <dim>\"");
    require(a >= 0 && b > 0 && b <= 100000, path, "line 1: implausible header " + line);
    n = a;
    d = b;
  }
  require(d == dim, path, "vectors have " + std::to_string(d) + " dimensions, the model needs " + std::to_string(dim));
  rep.from_file = true;
  float* W = w.data_ptr<float>();
  std::vector<float> row(static_cast<size_t>(d));
  std::vector<char> seen(size_t(vocab.size()), 0);
  int64_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() && in.peek() == EOF) break;
    const std::string where = path + ":" + std::to_string(lineno);
    require(rep.file_words < n, where, "more rows than the header's " + std::to_string(n));
    size_t sp = line.find(' ');
    require(sp != std::string::npos && sp > 0, where, "row must be \"word v_1 … v_D\"");
    const std::string word = line.substr(0, sp);
    const char* s = line.c_str() + sp;
    for (int64_t k = 0; k < d; ++k) {
      char* end = nullptr;
      errno = 0;
      float v = std::strtof(s, &end);
      require(end != s && errno != ERANGE, where, "row has " + std::to_string(k) + " numbers, expected " + std::to_string(d));
      require(std::isfinite(v), where, "non-finite value");
      row[size_t(k)] = v;
      s = end;
    }
    while (*s == ' ' || *s == '\t') ++s;
    require(*s == '\0', where, "row has more than " + std::to_string(d) + " numbers");
    ++rep.file_words;
    if (vocab.contains(word)) {
      int64_t i = vocab.index(word);
      if (i >= 4 || vocab.kind() == Vocab::Kind::kSpeakers) {  // specials keep the random init
        std::memcpy(W + i * d, row.data(), size_t(d) * sizeof(float));
        if (!seen[size_t(i)]) {
          seen[size_t(i)] = 1;
          ++rep.found;
        }
      }
    }
  }
  require(rep.file_words == n, path, "truncated: header says " + std::to_string(n) + " rows, file has " +
                                         std::to_string(rep.file_words));
  rep.random = vocab.size() - rep.found;
  if (report) *report = rep;
  return w;
}

}  // namespace ha2g
