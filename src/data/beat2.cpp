// BEAT2 folder listing (see beat2.h).
#include "data/beat2.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g::data {
namespace {
namespace fs = std::filesystem;

std::string trim(std::string s) {
  const char* ws = " \t\r\"'";
  s.erase(0, s.find_first_not_of(ws));
  const auto e = s.find_last_not_of(ws);
  s.erase(e == std::string::npos ? 0 : e + 1);
  return s;
}

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string c;
  while (std::getline(ss, c, ',')) out.push_back(trim(c));
  return out;
}

// "2_scott_0_1_1" → speaker number 2 and name "2_scott"; false when the id does not look like BEAT's.
bool parse_take(const std::string& id, int& speaker, std::string& speaker_name) {
  const auto a = id.find('_');
  if (a == std::string::npos || a == 0 || a > 4) return false;
  for (size_t i = 0; i < a; ++i)
    if (id[i] < '0' || id[i] > '9') return false;
  const auto b = id.find('_', a + 1);
  if (b == std::string::npos || b == a + 1) return false;
  speaker = std::stoi(id.substr(0, a));
  speaker_name = id.substr(0, b);
  return true;
}

}  // namespace

std::vector<int> parse_speaker_list(const std::string& s) {
  std::vector<int> out;
  for (const auto& c : cells(s)) {
    if (c.empty()) continue;
    size_t used = 0;
    int v = -1;
    try {
      v = std::stoi(c, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    require(used == c.size() && v >= 0 && v < 10000, "--speakers", "expected numbers like 2,4, got '" + s + "'");
    out.push_back(v);
  }
  require(!out.empty(), "--speakers", "no speaker given");
  return out;
}

Beat2Listing beat2_clips(const std::string& root, const Beat2Options& opt) {
  const fs::path r(root);
  const std::string csv = (r / "train_test_split.csv").string();
  require(fs::is_directory(r), root, "no such folder");
  require(fs::is_regular_file(csv), root,
          "not a BEAT2 folder: no train_test_split.csv (expected smplxflame_30/, wave16k/, textgrid/ and the split CSV)");
  std::stringstream in(read_file(csv, size_t(16) << 20));
  std::string line;
  require(bool(std::getline(in, line)), csv, "empty file");
  const auto head = cells(line);
  const auto col = [&](const char* n) {
    auto it = std::find(head.begin(), head.end(), n);
    return it == head.end() ? -1 : int(it - head.begin());
  };
  const int ci = col("id"), ct = col("type");
  require(ci >= 0 && ct >= 0, csv, "expected a header with the columns id and type");
  Beat2Listing out;
  nlohmann::json& rep = out.report;
  rep = {{"root", root}, {"takes", 0}, {"used", {{"train", 0}, {"val", 0}, {"test", 0}}}, {"skipped", nlohmann::json::object()}};
  auto skip = [&](const std::string& why) { rep["skipped"][why] = rep["skipped"].value(why, int64_t(0)) + 1; };
  int64_t lineno = 1;
  std::map<std::string, int64_t> per_split;
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    require(lineno < 2000000, csv, "too many rows");
    const auto c = cells(line);
    require(int(c.size()) > std::max(ci, ct), csv + ":" + std::to_string(lineno), "missing id or type");
    const std::string id = c[size_t(ci)];
    std::string type = c[size_t(ct)];
    rep["takes"] = rep["takes"].get<int64_t>() + 1;
    int spk = 0;
    std::string spk_name;
    require(parse_take(id, spk, spk_name) && id.size() < 200 && id.find('/') == std::string::npos, csv + ":" + std::to_string(lineno),
            "take id '" + id + "' is not like BEAT's 2_scott_0_1_1");
    if (type == "additional") {
      if (!opt.additional) {
        skip("additional take");
        continue;
      }
      type = "train";
    }
    if (type != "train" && type != "val" && type != "test") {
      skip("split '" + type + "'");
      continue;
    }
    if (!opt.speakers.empty() && std::find(opt.speakers.begin(), opt.speakers.end(), spk) == opt.speakers.end()) {
      skip("other speaker");
      continue;
    }
    if (opt.max_clips > 0 && per_split[type] >= opt.max_clips) {
      skip("beyond --max-clips");
      continue;
    }
    ClipSpec s;
    s.name = id;
    s.keypoints = "smplxflame_30/" + id + ".npz";
    s.audio = "wave16k/" + id + ".wav";
    s.words_file = "textgrid/" + id + ".TextGrid";
    s.video = id;
    s.speaker = spk_name;
    s.split = type;
    s.line = lineno;
    bool ok = true;
    for (const auto* f : {&s.keypoints, &s.audio, &s.words_file})
      if (!fs::is_regular_file(r / *f)) {
        skip("missing " + f->substr(0, f->find('/')));
        ok = false;
        break;
      }
    if (!ok) continue;
    ++per_split[type];
    rep["used"][type] = per_split[type];
    out.clips.push_back(std::move(s));
  }
  require(!out.clips.empty(), root, "no usable take (report: " + rep.dump() + ")");
  return out;
}

}  // namespace ha2g::data
