// Raw skeleton tables (bones, mean vectors, angle statistics, hierarchy levels) as C arrays.
#pragma once

namespace ha2g::tables {
struct BoneRow {
  int parent, child;
  double length;
};
struct LevelRow {
  const int* bones;
  int n;
};
struct SkeletonTable {
  int n_bones;
  const BoneRow* bones;
  const double* mean_dir_vec;
  int mean_dir_vec_len;
  const double* mean_pose;
  int mean_pose_len;
  const int (*angle_pairs)[2];
  int n_angle_pairs;
  const double *avg_angle, *var_angle, *change_angle;
  const LevelRow* levels;
  int n_levels;
};
extern const SkeletonTable ted_expressive;
extern const SkeletonTable ted_gesture;
}  // namespace ha2g::tables
