// `ha2g motion convert` as a library call (the CLI, tests and tools share it): any supported motion file
// → our keypoints (.json/.npy) or a BVH (our skeleton, the input's own, or any character), resampled
// with the dataset builder's resampler.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "motion/convert.h"
#include "render/motion.h"

namespace ha2g {

struct MotionConvertOptions {
  double fps = 15;                   // output frame rate
  std::string skeleton;              // "" = ted_expressive (or the input's, for our own files)
  motion::SourceOptions source;      // BVH map, SMPL-X model and world, --source-fps
  std::string bvh_skeleton;          // .bvh output onto this character ("" = see convert_motion)
  std::string bvh_map;               // map for --bvh-skeleton ("" = the source map / detected)
};

struct MotionConvertReport {
  std::string output;
  int64_t source_frames = 0, frames = 0;
  double source_fps = 0, fps = 0, seconds = 0;
  std::string source_detail, output_detail;
  std::vector<std::string> warnings;
  std::string summary;  // one line
};

// Any input we read as a motion: .bvh / .npz (motion/convert.h) or our gestures.json / .npy (render/motion.h).
// Keypoints (T, J, 3) at the source rate; `fps` of .npy inputs (which carry none) is source.source_fps or 15.
Motion load_any_motion(const std::string& path, const MotionConvertOptions& opt, std::string* detail = nullptr,
                       std::vector<std::string>* warnings = nullptr);

// IN → OUT by their extensions. A .bvh output goes onto --bvh-skeleton when given; else a BVH input goes
// back onto its own hierarchy; else ha2g's own skeleton BVH (render/bvh.h). Atomic; Error (one line) on
// bad input, with nothing written.
MotionConvertReport convert_motion(const std::string& in, const std::string& out, const MotionConvertOptions& opt);

// `ha2g motion info`: what a motion file holds (format, frames, rate, skeleton, joint map, header notes).
nlohmann::json motion_file_info(const std::string& path, const MotionConvertOptions& opt);

}  // namespace ha2g
