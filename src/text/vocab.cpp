// Word and speaker vocabularies (see vocab.h).
#include "text/vocab.h"

#include "common/error.h"

namespace ha2g {

Vocab::Vocab(Kind kind) : kind_(kind) {
  if (kind == Kind::kWords) {
    for (const char* s : {"<PAD>", "<SOS>", "<EOS>", "<UNK>"}) add(s);
  } else {
    add("");  // row 0: no speaker (the published speaker ids start at 1)
  }
}

int64_t Vocab::add(const std::string& word) {
  auto it = map_.find(word);
  if (it != map_.end()) return it->second;
  int64_t i = int64_t(words_.size());
  words_.push_back(word);
  map_.emplace(word, i);
  return i;
}

int64_t Vocab::index(const std::string& word) const {
  auto it = map_.find(word);
  if (it != map_.end()) return it->second;
  return kind_ == Kind::kWords ? kUnk : 0;
}

const std::string& Vocab::word(int64_t i) const {
  if (i < 0 || i >= size()) fail("vocabulary", "index " + std::to_string(i) + " out of range (size " + std::to_string(size()) + ")");
  return words_[size_t(i)];
}

nlohmann::json Vocab::to_json() const {
  return {{"kind", kind_ == Kind::kWords ? "words" : "speakers"}, {"words", words_}};
}

Vocab Vocab::from_json(const nlohmann::json& j, const std::string& where) {
  require(j.is_object() && j.contains("kind") && j["kind"].is_string() && j.contains("words") && j["words"].is_array(),
          where, "vocabulary must be an object with \"kind\" and \"words\"");
  const std::string k = j["kind"].get<std::string>();
  require(k == "words" || k == "speakers", where, "unknown vocabulary kind '" + k + "'");
  Vocab v(k == "words" ? Kind::kWords : Kind::kSpeakers);
  const auto& w = j["words"];
  const size_t n_special = size_t(v.size());
  require(w.size() >= n_special, where, "vocabulary lacks its special rows");
  for (size_t i = 0; i < w.size(); ++i) {
    require(w[i].is_string(), where, "vocabulary entry " + std::to_string(i) + " is not a string");
    const std::string s = w[i].get<std::string>();
    if (i < n_special) {
      require(s == v.words_[i], where, "vocabulary row " + std::to_string(i) + " must be '" + v.words_[i] + "'");
      continue;
    }
    require(!v.contains(s), where, "duplicate vocabulary entry '" + s + "'");
    v.add(s);
  }
  return v;
}

}  // namespace ha2g
