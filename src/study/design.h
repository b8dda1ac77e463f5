// The blinded design of a user study: which clips, and for every participant the order of the clips and
// the placement of the methods (positions A, B, C, ...) in each clip's side-by-side video, all drawn from
// one seed; and the key file that un-blinds it (key.json, kept apart from what participants see).
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ha2g::study {

// The three questions of the seed's §10, in the order of the form and of the answer CSV's columns.
inline constexpr int kQuestions = 3;
inline constexpr const char* kQuestionIds[kQuestions] = {"naturalness", "smoothness", "synchrony"};

// A uniformly random permutation of 0..n−1 (Fisher–Yates on splitmix64 of `seed`; platform-independent).
std::vector<int64_t> seeded_permutation(int64_t n, uint64_t seed);
// `n` distinct items of 0..available−1 drawn from `seed`, ascending. Error when n > available or n < 1.
std::vector<int64_t> choose_items(int64_t available, int64_t n, uint64_t seed);
// "A", "B", ..., "Z" (at most 26 positions).
std::string position_label(int64_t position);

struct StudyParticipant {
  std::string id;                             // "p01"
  std::vector<int64_t> clip_order;            // clip indices in the order the form shows them
  std::vector<std::vector<int64_t>> placement;  // [clip][position] → method index
};

struct StudyKey {
  std::string study_id;                 // ties answers to this key (in every CSV row)
  uint64_t seed = 0;
  std::vector<std::string> methods;     // method names (labels of ha2g compare; "Ground truth")
  std::vector<std::string> method_sources;  // model file of each method ("" for the ground truth)
  std::vector<std::string> clips;       // clip ids "c01", ...
  std::vector<nlohmann::json> clip_sources;  // where each clip came from (dataset window or audio file)
  std::vector<StudyParticipant> participants;

  int64_t participant_index(const std::string& id) const;  // −1 when unknown
  int64_t clip_index(const std::string& id) const;         // −1 when unknown
};

// Draws the design: for participant p and clip c the placement is seeded_permutation(methods) of
// derive_seed(seed, kStudy, ·) for (p, c), the clip order one permutation per participant. Ids are
// zero-padded to the count's width. Error on no method, more than 26 methods, no clip or no participant.
StudyKey make_design(const std::vector<std::string>& methods, const std::vector<std::string>& method_sources,
                     const std::vector<nlohmann::json>& clip_sources, int64_t participants, uint64_t seed);

// key.json: {"format": "ha2g-study-key", "version": 1, "study", "seed", "methods": [{"name", "model"}],
// "clips": [{"id", "source"}], "participants": [{"id", "clip_order": [clip ids], "placement":
// {clip id: {position: method name}}}]}.
nlohmann::json key_to_json(const StudyKey& key);
// Reads and validates key.json (every placement a permutation of the methods); Error naming `path`.
StudyKey read_key(const std::string& path);
StudyKey key_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace ha2g::study
