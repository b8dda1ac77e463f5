// Skeletons (TED-Expressive 43 joints / 42 bones / 6 levels; TED Gesture 10 / 9 / 3) and the pose
// representations of DESIGN §3: keypoints ↔ unit bone directions ↔ normalized vectors, hierarchy levels,
// palm normals and the joint angles used by the physical loss and Beat Consistency.
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

namespace ha2g {

struct Bone {
  int parent, child;
  double length;  // mean bone length (dataset units)
};

struct Skeleton {
  std::string name;                           // "ted_expressive" | "ted_gesture"
  int n_joints = 0;
  std::vector<std::string> joint_names;       // n_joints
  std::vector<Bone> bones;                    // in pose-vector order (bone j at columns 3j..3j+2)
  std::vector<std::vector<int>> level_bones;  // per hierarchy level, bone indices (column order of that level)
  std::vector<double> mean_dir_vec;           // 3·n_bones, mean of unit dir vecs (not itself unit length)
  std::vector<double> mean_pose;              // 3·n_joints
  std::vector<std::pair<int, int>> angle_pairs;  // indices into the angle vectors (bones, then palm normals)
  std::vector<double> avg_angle, var_angle, change_angle;  // per angle pair (in [0,1] units of π)
  bool has_palms = false;                     // TED-Expressive: vectors 42/43 are the palm normals
  std::pair<int, int> left_palm{-1, -1}, right_palm{-1, -1};  // bones whose cross product is the palm normal
  std::vector<int> face_bones;                // bones copied with the published one-column shift (cascade quirk)
  int wrist_joints[2] = {-1, -1};             // (left, right) wrist joints for the motion filter

  int n_bones() const { return int(bones.size()); }
  int pose_dim() const { return 3 * n_bones(); }
  int n_levels() const { return int(level_bones.size()); }
  int level_dim(int level) const { return 3 * int(level_bones.at(size_t(level)).size()); }  // level 0-based
  // Column indices (into the full pose vector) of a 0-based level, 3 per bone.
  std::vector<int64_t> level_columns(int level) const;
  torch::Tensor mean_dir_vec_tensor() const;  // (pose_dim,) float32
  torch::Tensor mean_pose_tensor() const;     // (n_joints, 3) float32
};

const Skeleton& ted_expressive();
const Skeleton& ted_gesture();
// "ted_expressive" / "expressive" / "ted_gesture" / "gesture"; Error otherwise.
const Skeleton& skeleton_by_name(const std::string& name);
// The skeleton whose pose dim (126 or 27) or joint count (43 or 10) matches; Error otherwise.
const Skeleton& skeleton_for_pose_dim(int64_t pose_dim);
const Skeleton& skeleton_for_joints(int64_t n_joints);

// (..., J, 3) or (..., 3J) keypoints → (..., B, 3) unit bone directions (F.normalize, eps 1e-12).
torch::Tensor keypoints_to_dir_vec(const torch::Tensor& keypoints, const Skeleton& sk);
// (..., B, 3) or (..., 3B) direction vectors (used as given, no re-normalization) → (..., J, 3) keypoints
// with joint 0 at the origin and child = parent + length · v.
torch::Tensor dir_vec_to_keypoints(const torch::Tensor& dir_vec, const Skeleton& sk);
// Normalized vectors: d − mean_dir_vec (and back). Shapes (..., 3B) or (..., B, 3) kept.
torch::Tensor normalize_dir_vec(const torch::Tensor& dir_vec, const Skeleton& sk);
torch::Tensor denormalize_dir_vec(const torch::Tensor& normalized, const Skeleton& sk);

// Columns of a 0-based level from (..., 3B) vectors → (..., level_dim).
torch::Tensor level_slice(const torch::Tensor& vec, const Skeleton& sk, int level);

// The angle vectors: (..., 3B) → (..., B [+2 palm normals], 3), each L2-normalized (eps 1e-12).
torch::Tensor angle_vectors(const torch::Tensor& dir_vec, const Skeleton& sk);
// Angles of the angle pairs in units of π: acos(clamp(v_i·v_j, −c, c)) / π with c = 1 − clamp_eps.
// (..., 3B) → (..., n_pairs). clamp_eps = 1e-7 for the physical loss, 0 for BC and statistics.
torch::Tensor joint_angles(const torch::Tensor& dir_vec, const Skeleton& sk, double clamp_eps = 0.0);

// Linear resampling of a (n, J, 3) sequence to 15 fps as the published resample_pose_seq:
// x = arange(0, n, n/(duration·fps)), linear interpolation with extrapolation. Keeps the dtype.
torch::Tensor resample_pose_seq(const torch::Tensor& poses, double duration_s, double fps = 15.0);

// Python's round() (half to even), used wherever the published code calls round.
int64_t round_half_even(double x);

}  // namespace ha2g
