// Seeded blinding of a user study and its key file (see design.h).
#include "study/design.h"

#include <algorithm>
#include <cstdio>
#include <set>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/seeds.h"

namespace ha2g::study {
namespace {
// splitmix64: the generator of the permutations (the same numbers on every platform and compiler).
struct SplitMix {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n): rejection of the top remainder, so no value is favoured.
  uint64_t below(uint64_t n) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t v;
    do v = next();
    while (v >= limit);
    return v % n;
  }
};

std::string padded_id(char prefix, int64_t i, int64_t count) {
  const int width = std::max<int>(2, int(std::to_string(count).size()));
  char b[32];
  std::snprintf(b, sizeof b, "%c%0*lld", prefix, width, (long long)(i + 1));
  return b;
}

// Index streams of kStudy: the clip choice (0), the clip orders (1 + p) and the placements (2^32 + p·2^20 + c).
constexpr uint64_t kPlacementBase = uint64_t(1) << 32;
}  // namespace

std::vector<int64_t> seeded_permutation(int64_t n, uint64_t seed) {
  std::vector<int64_t> v(size_t(std::max<int64_t>(n, 0)));
  for (int64_t i = 0; i < n; ++i) v[size_t(i)] = i;
  SplitMix g{seed};
  for (int64_t i = n - 1; i > 0; --i) std::swap(v[size_t(i)], v[g.below(uint64_t(i + 1))]);
  return v;
}

std::vector<int64_t> choose_items(int64_t available, int64_t n, uint64_t seed) {
  require(n >= 1, "--clips", "need at least one clip");
  require(n <= available, "--clips",
          std::to_string(n) + " clips asked for but only " + std::to_string(available) + " are available");
  std::vector<int64_t> p = seeded_permutation(available, derive_seed(seed, SeedStream::kStudy, 0));
  p.resize(size_t(n));
  std::sort(p.begin(), p.end());
  return p;
}

std::string position_label(int64_t position) {
  require(position >= 0 && position < 26, "study", "at most 26 positions (A..Z)");
  return std::string(1, char('A' + position));
}

int64_t StudyKey::participant_index(const std::string& id) const {
  for (size_t i = 0; i < participants.size(); ++i)
    if (participants[i].id == id) return int64_t(i);
  return -1;
}
int64_t StudyKey::clip_index(const std::string& id) const {
  const auto it = std::find(clips.begin(), clips.end(), id);
  return it == clips.end() ? -1 : int64_t(it - clips.begin());
}

StudyKey make_design(const std::vector<std::string>& methods, const std::vector<std::string>& method_sources,
                     const std::vector<nlohmann::json>& clip_sources, int64_t participants, uint64_t seed) {
  require(!methods.empty(), "--models", "no method to compare");
  require(methods.size() <= 26, "--models", "at most 26 methods (positions A..Z)");
  require(method_sources.size() == methods.size(), "study", "one source per method");
  require(std::set<std::string>(methods.begin(), methods.end()).size() == methods.size(), "--models",
          "two methods with one name");
  require(!clip_sources.empty(), "--clips", "no clip");
  require(participants >= 1 && participants <= 10000, "--participants", "must be 1..10000");
  require(clip_sources.size() < (size_t(1) << 20), "--clips", "too many clips");
  StudyKey k;
  k.seed = seed;
  k.methods = methods;
  k.method_sources = method_sources;
  k.clip_sources = clip_sources;
  const int64_t C = int64_t(clip_sources.size()), M = int64_t(methods.size());
  for (int64_t c = 0; c < C; ++c) k.clips.push_back(padded_id('c', c, C));
  for (int64_t p = 0; p < participants; ++p) {
    StudyParticipant sp;
    sp.id = padded_id('p', p, participants);
    sp.clip_order = seeded_permutation(C, derive_seed(seed, SeedStream::kStudy, 1 + uint64_t(p)));
    for (int64_t c = 0; c < C; ++c)
      sp.placement.push_back(seeded_permutation(
          M, derive_seed(seed, SeedStream::kStudy, kPlacementBase + (uint64_t(p) << 20) + uint64_t(c))));
    k.participants.push_back(std::move(sp));
  }
  // The id: a hash of the whole design, so answers made for another draw are recognised.
  uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a of the key's JSON
  for (unsigned char ch : key_to_json(k).dump()) h = (h ^ ch) * 0x100000001b3ULL;
  char id[17];
  std::snprintf(id, sizeof id, "%016llx", (unsigned long long)h);
  k.study_id = id;
  return k;
}

nlohmann::json key_to_json(const StudyKey& k) {
  nlohmann::json j = {{"format", "ha2g-study-key"}, {"version", 1}, {"study", k.study_id}, {"seed", k.seed}};
  j["methods"] = nlohmann::json::array();
  for (size_t m = 0; m < k.methods.size(); ++m)
    j["methods"].push_back({{"name", k.methods[m]}, {"model", m < k.method_sources.size() ? k.method_sources[m] : ""}});
  j["clips"] = nlohmann::json::array();
  for (size_t c = 0; c < k.clips.size(); ++c)
    j["clips"].push_back({{"id", k.clips[c]}, {"source", c < k.clip_sources.size() ? k.clip_sources[c] : nlohmann::json()}});
  j["participants"] = nlohmann::json::array();
  for (const auto& p : k.participants) {
    nlohmann::json pj = {{"id", p.id}, {"clip_order", nlohmann::json::array()}, {"placement", nlohmann::json::object()}};
    for (int64_t c : p.clip_order) pj["clip_order"].push_back(k.clips[size_t(c)]);
    for (size_t c = 0; c < p.placement.size(); ++c) {
      nlohmann::json pos = nlohmann::json::object();
      for (size_t i = 0; i < p.placement[c].size(); ++i) pos[position_label(int64_t(i))] = k.methods[size_t(p.placement[c][i])];
      pj["placement"][k.clips[c]] = pos;
    }
    j["participants"].push_back(pj);
  }
  return j;
}

StudyKey key_from_json(const nlohmann::json& j, const std::string& where) {
  auto bad = [&](const std::string& what) { fail(where, "not a valid study key: " + what); };
  try {
    if (!j.is_object() || j.value("format", "") != "ha2g-study-key") bad("\"format\" is not \"ha2g-study-key\"");
    if (j.value("version", 0) != 1) bad("unsupported version");
    StudyKey k;
    k.study_id = j.at("study").get<std::string>();
    k.seed = j.at("seed").get<uint64_t>();
    std::set<std::string> names;
    for (const auto& m : j.at("methods")) {
      k.methods.push_back(m.at("name").get<std::string>());
      k.method_sources.push_back(m.value("model", ""));
      if (!names.insert(k.methods.back()).second) bad("method '" + k.methods.back() + "' twice");
    }
    if (k.methods.empty() || k.methods.size() > 26) bad("1..26 methods expected");
    for (const auto& c : j.at("clips")) {
      k.clips.push_back(c.at("id").get<std::string>());
      k.clip_sources.push_back(c.value("source", nlohmann::json()));
    }
    if (k.clips.empty() || std::set<std::string>(k.clips.begin(), k.clips.end()).size() != k.clips.size())
      bad("no clips, or a clip id twice");
    std::set<std::string> pids;
    for (const auto& pj : j.at("participants")) {
      StudyParticipant p;
      p.id = pj.at("id").get<std::string>();
      if (!pids.insert(p.id).second) bad("participant '" + p.id + "' twice");
      for (const auto& c : pj.at("clip_order")) p.clip_order.push_back(k.clip_index(c.get<std::string>()));
      std::vector<int64_t> sorted = p.clip_order;
      std::sort(sorted.begin(), sorted.end());
      for (size_t i = 0; i < sorted.size(); ++i)
        if (sorted[i] != int64_t(i)) bad(p.id + ": clip_order is not a permutation of the clips");
      if (sorted.size() != k.clips.size()) bad(p.id + ": clip_order is not a permutation of the clips");
      const auto& pl = pj.at("placement");
      for (const auto& cid : k.clips) {
        if (!pl.contains(cid)) bad(p.id + ": no placement for clip " + cid);
        const auto& pos = pl.at(cid);
        if (!pos.is_object() || pos.size() != k.methods.size()) bad(p.id + "/" + cid + ": one position per method expected");
        std::vector<int64_t> row;
        std::set<int64_t> seen;
        for (size_t i = 0; i < k.methods.size(); ++i) {
          const std::string label = position_label(int64_t(i));
          if (!pos.contains(label)) bad(p.id + "/" + cid + ": no position " + label);
          const auto it = std::find(k.methods.begin(), k.methods.end(), pos.at(label).get<std::string>());
          if (it == k.methods.end()) bad(p.id + "/" + cid + ": unknown method at " + label);
          row.push_back(int64_t(it - k.methods.begin()));
          if (!seen.insert(row.back()).second) bad(p.id + "/" + cid + ": a method at two positions");
        }
        p.placement.push_back(std::move(row));
      }
      k.participants.push_back(std::move(p));
    }
    if (k.participants.empty()) bad("no participants");
    return k;
  } catch (const nlohmann::json::exception& e) {
    fail(where, std::string("not a valid study key: ") + e.what());
  }
}

StudyKey read_key(const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path, size_t(256) << 20));
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("not valid JSON: ") + e.what());
  }
  return key_from_json(j, path);
}

}  // namespace ha2g::study
