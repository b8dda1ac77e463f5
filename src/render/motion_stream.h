// gestures.json / .npy / .bvh written while the motion is generated, a block of frames at a time, so an
// hour of gestures never sits in memory.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "render/motion.h"

namespace ha2g {
namespace motion {
class BvhRetargeter;
}

struct MotionStreamFiles {
  std::string json, npy, bvh;  // paths; "" = that format is not written
  // The BVH retargeted onto this character (its hierarchy); nullptr = ha2g's own skeleton (write_bvh).
  const motion::BvhRetargeter* bvh_character = nullptr;
};

// Byte for byte what write_motion_json, write_motion_npy and write_bvh (or BvhRetargeter::write) write for
// the whole motion_from_normalized(all frames, sk, fps, lengths) with Motion::info = finish()'s `info`.
// The NPY and BVH go straight into their (hidden, temporary) final files; the JSON's three frame arrays go
// to unnamed scratch files in its folder and are copied in after its head, which holds `info`, only known
// at the end. Every output is created (and so checked writable) by the constructor and renamed into place
// by finish(); destroyed unfinished (an error, an abandoned run), it leaves nothing behind.
class MotionFileStream {
 public:
  MotionFileStream(const MotionStreamFiles& files, const Skeleton& sk, double fps, BoneLengths lengths);
  ~MotionFileStream();
  MotionFileStream(const MotionFileStream&) = delete;
  MotionFileStream& operator=(const MotionFileStream&) = delete;

  // The next frames, normalized vectors (n, pose_dim); `total_frames` is the whole motion's length (the
  // files' headers hold it) and must be the same at every call.
  void append(const torch::Tensor& normalized, int64_t total_frames);
  int64_t frames_written() const;
  // Writes the JSON with `info` (model / settings / audio blocks) and moves every file into place; returns
  // their paths (json, npy, bvh order). Error unless exactly total_frames frames came.
  std::vector<std::string> finish(const nlohmann::json& info);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ha2g
