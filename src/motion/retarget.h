// BVH ↔ keypoints. Reading: FK of a BVH, the mapped joints (and rigid points) as our keypoints.
// Writing (retargeting): a keypoint motion on any BVH character's hierarchy and rest pose — per mapped
// bone the rotation that takes its rest direction to the keypoints' bone direction (swing; the twist
// comes from the parent so arms do not spin), joints between mapped ones solved the same way, joints
// with nothing mapped below them at rest, the root in place.
#pragma once
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "motion/joint_map.h"
#include "skeleton/skeleton.h"

namespace ha2g::motion {

// Keypoints of `sk` (T × J × 3 floats) from every motion line of `clip`: metres, the skeleton's dataset
// axes, keypoint 0 of the first frame at the origin. The map must cover the skeleton (require_complete).
std::vector<float> bvh_to_keypoints(const BvhClip& clip, const ResolvedMap& map, const Skeleton& sk);

struct RetargetOptions {
  // Solver sweeps over the hierarchy per frame. The first sweep is the swing/twist construction; later
  // sweeps re-aim each joint with its descendants as posed (a cyclic-coordinate refinement) and only
  // matter where joints between mapped ones bend (neck chains, collars, twist joints).
  int sweeps = 3;
};

struct RetargetStats {
  int64_t frames = 0;
  int solved_joints = 0;   // joints that have a mapped joint or point below them
  int rest_joints = 0;     // joints left at rest
  double mean_cos = 1;     // mean cosine between the keypoints' and the result's bone directions
  double min_cos = 1;
};

// Channel values (T × target.n_channels) that pose `target` like the keypoints `kp` (T × J × 3, dataset
// axes of `sk`, any units).
std::vector<float> keypoints_to_bvh(const float* kp, int64_t n_frames, const Skeleton& sk, const BvhSkeleton& target,
                                    const ResolvedMap& map, const RetargetOptions& opt = {}, RetargetStats* stats = nullptr);

}  // namespace ha2g::motion
