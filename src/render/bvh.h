// BVH export of a motion: a hierarchy built from the skeleton's bone table with per-frame joint rotations.
#pragma once
#include <memory>
#include <ostream>
#include <string>

#include "render/motion.h"

namespace ha2g {

struct BvhOptions {
  // Dataset units → BVH units (the table's spine→neck bone is 0.26 long).
  double scale = 100.0;
};

// The BVH text. Coordinates are turned 180° about x (dataset: y down, z away from the camera; BVH: y up,
// the character faces +z), which keeps it a proper rotation. The rest pose is the skeleton's mean direction
// per bone at the table's bone lengths. A joint with several child bones (neck, wrists, nose) gets one
// zero-offset branch joint per child ("<joint>.<child>") so every bone's direction is reproduced exactly:
// FK of the file gives the motion's keypoints with rigid bone lengths (BoneLengths::rigid), times `scale`,
// in BVH axes. Rotations are swing-only (no twist) relative to the parent, channels Zrotation Xrotation
// Yrotation in degrees; the root also has Xposition Yposition Zposition (always 0: joint 0 is the origin).
void write_bvh_stream(std::ostream& os, const Motion& m, const BvhOptions& opt = {});

// The same text in parts, for a motion that arrives a block of frames at a time: the hierarchy and MOTION
// header for `n_frames` frames, then the frames' lines from unit bone directions (T, B, 3)
// (unit_directions), any number of calls, n_frames in all.
class BvhFrameWriter {
 public:
  BvhFrameWriter(const Skeleton& sk, const BvhOptions& opt = {});
  ~BvhFrameWriter();
  void header(std::ostream& os, int64_t n_frames, double fps) const;
  void frames(std::ostream& os, const torch::Tensor& unit_dirs);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
std::string bvh_string(const Motion& m, const BvhOptions& opt = {});
void write_bvh(const std::string& path, const Motion& m, const BvhOptions& opt = {});  // atomic

}  // namespace ha2g
