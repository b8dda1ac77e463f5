// Clip manifest reader/writer (see manifest.h).
#include "data/manifest.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "common/atomic_file.h"
#include "common/error.h"
#include "motion/formats.h"

namespace ha2g::data {
namespace fs = std::filesystem;

namespace {
// A manifest of a million clips is far beyond any corpus; lines are bounded so one line cannot hold GBs.
constexpr size_t kMaxManifestBytes = size_t(256) << 20;
constexpr size_t kMaxLineBytes = size_t(16) << 20;
constexpr size_t kMaxClips = size_t(1) << 22;
}  // namespace

std::vector<ClipSpec> parse_manifest(std::string_view text, const std::string& path) {
  require(text.size() <= kMaxManifestBytes, path, "clip manifest larger than " + std::to_string(kMaxManifestBytes) + " bytes");
  std::vector<ClipSpec> clips;
  std::set<std::string> names;
  int64_t lineno = 0;
  for (size_t pos = 0; pos < text.size();) {
    size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    const std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    const std::string where = path + ":" + std::to_string(lineno);
    require(line.size() <= kMaxLineBytes, where, "line longer than " + std::to_string(kMaxLineBytes) + " bytes");
    require(clips.size() < kMaxClips, where, "more than " + std::to_string(kMaxClips) + " clips");
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception&) {
      fail(where, "not a JSON object");
    }
    require(j.is_object(), where, "not a JSON object");
    auto str = [&](const char* k, bool required) -> std::string {
      if (!j.contains(k)) {
        require(!required, where, std::string("missing \"") + k + "\"");
        return "";
      }
      require(j[k].is_string() && !j[k].get<std::string>().empty(), where, std::string("\"") + k + "\" must be a non-empty string");
      return j[k].get<std::string>();
    };
    ClipSpec c;
    c.line = lineno;
    c.name = str("name", true);
    c.audio = str("audio", true);
    c.keypoints = str("keypoints", true);
    c.video = str("video", false);
    if (c.video.empty()) c.video = c.name;
    c.speaker = str("speaker", false);
    if (c.speaker.empty()) c.speaker = c.video;
    // BVH and SMPL-X files carry their frame rate ("fps" then overrides it); .npy keypoints need one.
    if (j.contains("fps") || !motion::is_motion_file(c.keypoints)) {
      require(j.contains("fps") && j["fps"].is_number(), where, "missing numeric \"fps\" (keypoint frame rate)");
      c.fps = j["fps"].get<double>();
      require(std::isfinite(c.fps) && c.fps > 0 && c.fps <= 1000, where, "\"fps\" must be in (0, 1000]");
    }
    c.split = str("split", false);
    require(c.split.empty() || c.split == "train" || c.split == "val" || c.split == "test", where,
            "\"split\" must be train, val or test");
    c.transcript = str("transcript", false);
    if (!j.contains("words")) {
      // Checked by the build: only --words-from asr|align can do without.
    } else if (j["words"].is_string()) {
      c.words_file = j["words"].get<std::string>();
      require(!c.words_file.empty(), where, "\"words\" must be a non-empty file name");
    } else {
      require(j["words"].is_array(), where, "\"words\" must be a file name or an array of [word, start, end]");
      c.inline_words = true;
      for (const auto& w : j["words"]) {
        require(w.is_array() && w.size() == 3 && w[0].is_string() && w[1].is_number() && w[2].is_number(), where,
                "inline words must be [word, start, end]");
        c.words.push_back({w[0].get<std::string>(), w[1].get<double>(), w[2].get<double>()});
      }
    }
    require(names.insert(c.name).second, where, "duplicate clip name '" + c.name + "'");
    clips.push_back(std::move(c));
  }
  require(!clips.empty(), path, "manifest lists no clips");
  return clips;
}

std::vector<ClipSpec> read_manifest(const std::string& dir) {
  const std::string path = (fs::path(dir) / "clips.jsonl").string();
  require(fs::is_regular_file(path), path, "clip manifest not found (a dataset build needs DIR/clips.jsonl)");
  return parse_manifest(read_file(path, kMaxManifestBytes), path);
}

std::vector<std::string> paths_outside(const std::vector<ClipSpec>& clips, const std::string& dir) {
  std::error_code ec;
  fs::path root = fs::weakly_canonical(fs::absolute(dir, ec), ec);
  std::vector<std::string> out;
  auto check = [&](const ClipSpec& c, const std::string& rel) {
    if (rel.empty()) return;
    fs::path p = fs::weakly_canonical(fs::path(dir) / rel, ec);  // ".." and symlinks resolved
    auto r = p.lexically_relative(root);
    if (r.empty() || *r.begin() == "..") out.push_back(c.name + ": " + rel + " (" + p.string() + ")");
  };
  for (const auto& c : clips) {
    check(c, c.audio);
    check(c, c.keypoints);
    if (!c.inline_words) check(c, c.words_file);
    // A transcript is a file only when one of that name exists (else it is the text itself).
    if (!c.transcript.empty() && fs::is_regular_file(fs::path(dir) / c.transcript, ec)) check(c, c.transcript);
  }
  return out;
}

void write_manifest(const std::string& dir, const std::vector<ClipSpec>& clips) {
  write_file_atomic((fs::path(dir) / "clips.jsonl").string(), [&](std::ostream& o) {
    for (const auto& c : clips) {
      nlohmann::json j{{"name", c.name}, {"audio", c.audio}, {"keypoints", c.keypoints}, {"video", c.video},
                       {"speaker", c.speaker}};
      if (c.fps > 0) j["fps"] = c.fps;
      if (!c.split.empty()) j["split"] = c.split;
      if (!c.transcript.empty()) j["transcript"] = c.transcript;
      if (!c.has_words()) {
        // no words: --words-from asr|align
      } else if (c.inline_words) {
        nlohmann::json w = nlohmann::json::array();
        for (const auto& x : c.words) w.push_back({x.text, x.start, x.end});
        j["words"] = w;
      } else {
        j["words"] = c.words_file;
      }
      o << j.dump() << "\n";
    }
  });
}

}  // namespace ha2g::data
