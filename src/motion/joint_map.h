// Joint maps: which BVH joint (or which rigid point of a joint) is each of our keypoints. Presets for
// BEAT v1 (`beat`), ZEGGS (`zeggs`), GENEA 2022/23 Talking With Hands (`genea`) and our own BVH export
// (`ha2g`); anything else through a YAML file (docs/motion.md; `ha2g motion maps --show NAME` prints
// a preset as a template).
#pragma once
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "skeleton/skeleton.h"

namespace ha2g::motion {

struct MapEntry {
  std::string keypoint;  // one of keypoint_names()
  std::string joint;     // BVH joint name
  bool has_offset = false;
  Vec3 offset{0, 0, 0};  // a rigid point in the joint's rest frame (file units), for eyes, ears, nose…
};

struct JointMap {
  std::string name;               // preset name or file path (for messages)
  double units_per_metre = 0;     // BVH units per metre; 0 = auto (from the rest spine–neck distance)
  std::string up = "auto";        // the BVH's up axis ("+y", "-z", …) or "auto" (rest spine → neck)
  std::string forward = "auto";   // the direction the character faces, or "auto" (from the shoulders)
  bool ignore_missing = false;    // joints the file lacks leave their keypoints unmapped (else an error)
  std::vector<MapEntry> entries;
};

const std::vector<std::string>& joint_map_presets();  // beat, genea, ha2g, zeggs
// The YAML text of a preset; Error listing the presets for an unknown name.
const std::string& joint_map_preset_yaml(const std::string& name);
// Parses a map from YAML text; `source` names it in errors (unknown keys, keypoints or malformed entries).
JointMap parse_joint_map(const std::string& yaml, const std::string& source);
// A preset name or a YAML file path.
JointMap load_joint_map(const std::string& name_or_path);
// The preset whose joints a skeleton has ("" when none fits): ha2g, genea, beat (metacarpal joints such as
// RightHandIndex), zeggs.
std::string detect_joint_map(const BvhSkeleton& bvh);

// A map resolved against one BVH hierarchy.
struct ResolvedMap {
  std::string name;
  std::vector<int> joint;          // per keypoint_names() entry: BVH joint index, −1 when unmapped
  std::vector<Vec3> offset;        // rigid offset in that joint's rest frame (file units; 0 when none)
  std::vector<bool> has_offset;
  Mat3 bvh_to_camera;              // BVH axes → camera frame (keypoints.h)
  double metres_per_unit = 0.01;
  bool mapped(int k) const { return joint[size_t(k)] >= 0; }
};

// Checks that every joint the map names exists in `bvh` (Error "<map>: joint 'X' is not in <source>
// (its joints: …)"), works out the axes and units, and returns the per-keypoint lookup.
ResolvedMap resolve_joint_map(const JointMap& map, const BvhSkeleton& bvh, const std::string& bvh_source);
// The same map, or an Error naming the keypoints of `sk` it leaves unmapped.
void require_complete(const ResolvedMap& map, const Skeleton& sk, const std::string& bvh_source);

}  // namespace ha2g::motion
