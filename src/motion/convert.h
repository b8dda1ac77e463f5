// Motion files in and out at the level the commands use them: any supported file (BVH, SMPL-X .npz) →
// keypoints of one of our skeletons with its frame rate, and keypoints → a BVH on a given character.
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

#include "motion/bvh.h"
#include "motion/formats.h"
#include "motion/joint_map.h"
#include "motion/retarget.h"
#include "motion/smplx.h"
#include "skeleton/skeleton.h"

namespace ha2g::motion {

struct SourceOptions {
  std::string bvh_map;                    // preset or YAML file; "" = detected from the joint names
  std::string smplx_model;                // SMPLX_*.npz: rest skeleton from the clip's betas
  SmplxWorld smplx_world = SmplxWorld::y_up;
  double source_fps = 0;                  // > 0 overrides the file's frame rate
  double fallback_fps = 15;               // frame rate for a BVH whose header contradicts its motion lines
  bool warn = true;                       // print warnings (inconsistent headers, …) to stderr
};

struct KeypointClip {
  torch::Tensor keypoints;   // (T, J, 3) float32, metres, dataset axes of the skeleton
  double fps = 0;            // of the source (not resampled)
  std::string kind;          // "bvh" | "smplx"
  std::string detail;        // one line: joint map / skeleton used, frames, header notes
  std::vector<std::string> warnings;
};

// Reads a .bvh or .npz as keypoints of `sk`. Error (one line, naming the file) on anything invalid.
KeypointClip load_motion_keypoints(const std::string& path, const Skeleton& sk, const SourceOptions& opt = {});

// Retargeting onto one character: parses and checks the character's BVH and the joint map up front
// (so a command fails before any work), then writes any number of motions onto it.
class BvhRetargeter {
 public:
  BvhRetargeter(const std::string& character_bvh, const std::string& map_spec);  // map "" = detected
  // keypoints (T, J, 3) of `sk` at `fps` → BVH file (atomic). Returns the retargeting statistics.
  RetargetStats write(const std::string& path, const torch::Tensor& keypoints, const Skeleton& sk, double fps) const;
  // Channel values only (T × channels), for tests and tools.
  std::vector<float> channels(const torch::Tensor& keypoints, const Skeleton& sk, RetargetStats* stats = nullptr) const;
  const BvhSkeleton& skeleton() const { return clip_.skeleton; }
  const ResolvedMap& map() const { return map_; }
  std::string describe() const;  // "zeggs map onto avatar.bvh (75 joints)"

 private:
  std::string path_;
  BvhClip clip_;  // header only
  ResolvedMap map_;
};

}  // namespace ha2g::motion
