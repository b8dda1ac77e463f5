// Word and speaker vocabularies (DESIGN §5): PAD 0, SOS 1, EOS 2, UNK 3, then words in first-seen order.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

namespace ha2g {

class Vocab {
 public:
  static constexpr int64_t kPad = 0, kSos = 1, kEos = 2, kUnk = 3;

  // A word vocabulary starts with the four special tokens "<PAD>", "<SOS>", "<EOS>", "<UNK>" (the
  // published names). A speaker vocabulary (words() = video ids) reserves only row 0 ("") so that
  // real speakers start at 1 as in the published code.
  enum class Kind { kWords, kSpeakers };
  explicit Vocab(Kind kind = Kind::kWords);

  Kind kind() const { return kind_; }
  // Adds `word` if new; returns its index either way.
  int64_t add(const std::string& word);
  // Index of `word`; UNK (words) or 0 (speakers: "unknown speaker") when absent.
  int64_t index(const std::string& word) const;
  bool contains(const std::string& word) const { return map_.count(word) != 0; }
  // The word at `i`; Error when out of range.
  const std::string& word(int64_t i) const;
  int64_t size() const { return int64_t(words_.size()); }
  const std::vector<std::string>& words() const { return words_; }
  bool operator==(const Vocab& o) const { return kind_ == o.kind_ && words_ == o.words_; }

  // {"kind": "words"|"speakers", "words": [...]} — every word in index order, specials included.
  nlohmann::json to_json() const;
  // Validates kind, the special rows and uniqueness; Error naming `where` otherwise.
  static Vocab from_json(const nlohmann::json& j, const std::string& where);

 private:
  Kind kind_;
  std::vector<std::string> words_;
  std::unordered_map<std::string, int64_t> map_;
};

}  // namespace ha2g
