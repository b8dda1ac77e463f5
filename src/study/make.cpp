// The study folder: blinded videos, forms and key (see make.h).
#include "study/make.h"

#include <filesystem>

#include "audio/features.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"

namespace ha2g::study {
namespace fs = std::filesystem;

namespace {
// The study folder as an absolute path without a trailing '/' ("study/" names the folder "study").
fs::path target_dir(const std::string& out) {
  require(!out.empty(), "--out", "no study folder given");
  fs::path p = fs::absolute(out).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();
  return p;
}
}  // namespace

void check_study_outputs(const std::string& out, const StudyMakeOptions& opt) {
  std::error_code ec;
  const fs::path dir = target_dir(out);
  require(opt.overwrite || !fs::exists(dir, ec) || (fs::is_directory(dir, ec) && fs::is_empty(dir, ec)), out,
          "exists and is not empty (give --overwrite to replace it, or another --out)");
  require(opt.overwrite || opt.key_out.empty() || !fs::exists(opt.key_out, ec), opt.key_out,
          "exists: the key of an earlier study (give --overwrite to replace it)");
}

StudyMakeReport make_study(const std::string& out, const std::vector<std::string>& methods,
                           const std::vector<std::string>& method_sources, const std::vector<StudyClip>& clips,
                           const StudyMakeOptions& opt) {
  std::vector<nlohmann::json> sources;
  for (size_t c = 0; c < clips.size(); ++c) {
    require(clips[c].motions.size() == methods.size(), "study", "clip " + std::to_string(c + 1) + " lacks a method's motion");
    require(!clips[c].audio16k.empty(), "study", "clip " + std::to_string(c + 1) + " has no speech");
    sources.push_back(clips[c].source);
  }
  check_study_outputs(out, opt);
  StudyMakeReport rep;
  rep.key = make_design(methods, method_sources, sources, opt.participants, opt.seed);
  const StudyKey& key = rep.key;

  const fs::path target = target_dir(out);
  ensure_dir(target.parent_path().string());
  const std::string built = make_temp_dir_for(target.string());
  try {
    Progress bar("study", int64_t(key.participants.size() * key.clips.size()), opt.progress);
    for (size_t p = 0; p < key.participants.size(); ++p) {
      const StudyParticipant& part = key.participants[p];
      const fs::path dir = fs::path(built) / part.id;
      ensure_dir(dir.string());
      for (size_t c = 0; c < key.clips.size(); ++c) {
        std::vector<const Motion*> panels;
        std::vector<std::string> captions;
        for (size_t i = 0; i < methods.size(); ++i) {
          panels.push_back(&clips[c].motions[size_t(part.placement[c][i])]);
          captions.push_back(position_label(int64_t(i)));
        }
        const auto& a = clips[c].audio16k;
        render_video((dir / (key.clips[c] + ".mp4")).string(), panels, captions, MelOptions{}.sample_rate,
                     audio_from_buffer(a.data(), int64_t(a.size())), opt.draw, opt.video, false);
        ++rep.videos;
        bar.step();
      }
      write_bytes_atomic((dir / "index.html").string(), participant_form_html(key, int64_t(p), opt.text));
    }
    bar.finish();
    write_bytes_atomic((fs::path(built) / "index.html").string(), study_index_html(key, opt.text));
    const std::string answers = (fs::path(built) / "answers").string();
    ensure_dir(answers);  // where the returned CSVs go (ha2g study score answers/*.csv)
    rep.key_path = opt.key_out.empty() ? (fs::path(out) / "key" / "key.json").string() : opt.key_out;
    const std::string key_text = key_to_json(key).dump(2) + "\n";
    if (opt.key_out.empty()) {
      ensure_dir((fs::path(built) / "key").string());
      write_bytes_atomic((fs::path(built) / "key" / "key.json").string(), key_text);
      replace_dir_atomic(built, target.string());
    } else {
      // The key first: a study folder without its key could never be scored.
      ensure_dir(fs::absolute(opt.key_out).parent_path().string());
      write_bytes_atomic(opt.key_out, key_text);
      replace_dir_atomic(built, target.string());
    }
  } catch (...) {
    std::error_code ignore;
    if (fs::exists(built, ignore)) remove_tree(built);
    throw;
  }
  return rep;
}

}  // namespace ha2g::study
