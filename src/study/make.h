// Writing a user study's folder (ha2g study make): for every participant a folder with one blinded
// side-by-side MP4 per clip (the methods in that participant's placement, captioned A, B, C, ...) and the
// HTML form; an index page; and the key (key.json) apart from what participants get.
#pragma once
#include <string>
#include <vector>

#include "render/draw.h"
#include "render/motion.h"
#include "render/video.h"
#include "study/design.h"
#include "study/form.h"

namespace ha2g::study {

// One clip: its speech and one motion per method (in the key's method order).
struct StudyClip {
  nlohmann::json source;        // where it came from (recorded in the key)
  std::vector<float> audio16k;  // mono 16 kHz
  std::vector<Motion> motions;
};

struct StudyMakeOptions {
  int64_t participants = 1;
  uint64_t seed = 0;
  std::string key_out;          // "" = <out>/key/key.json
  bool overwrite = false;       // replace an existing, non-empty <out>
  DrawOptions draw{320, 360};   // one panel
  VideoOptions video;
  StudyText text;
  bool progress = true;
};

struct StudyMakeReport {
  StudyKey key;
  std::string key_path;
  int64_t videos = 0;
};

// Error when `out` exists and is not empty, or `opt.key_out` exists, without opt.overwrite (checked
// before any work by the CLI, and again by make_study).
void check_study_outputs(const std::string& out, const StudyMakeOptions& opt);

// Draws the design, renders every participant × clip video, writes the pages and the key. The folder is
// built beside `out` and moved into place at the end (nothing half-made is left at `out`). Error on
// clips without the same number of motions as methods, an existing non-empty `out` (without overwrite),
// or any rendering problem.
StudyMakeReport make_study(const std::string& out, const std::vector<std::string>& methods,
                           const std::vector<std::string>& method_sources, const std::vector<StudyClip>& clips,
                           const StudyMakeOptions& opt);

}  // namespace ha2g::study
