// Dataset filters: the published per-window motion filters (MotionPreprocessor of the published
// expressive data loader) and the clip filters that keypoint-only input supports (DESIGN §10, §14).
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

#include "skeleton/skeleton.h"

namespace ha2g::data {

// Verdict codes as the published filtering_message (and the motion_filter fixture).
enum class WindowVerdict : int { kPass = 0, kPose = 1, kSpineAngle = 2, kMotion = 3 };
const char* verdict_name(WindowVerdict v);  // "PASS", "pose", "spine angle", "motion"

struct WindowFilterOptions {
  bool enabled = true;             // false = keep every window (published disable_filtering)
  double pose_diff_mean = 0.02;    // reject when mean |x − mean_pose| < this (nearly the mean pose)
  double spine_max_deg = 30;       // reject when the spine (joint 1 − joint 0) deviates from (0,−1,0) by max >
  double spine_mean_deg = 20;      //   … or by mean >
  double wrist_var = 0.0014;       // reject when both wrists' summed xyz variance < this
  int64_t min_words = 2;           // the published "≥ 2 words" rule (applied by the builder)
};

struct WindowDiagnostics {
  double pose_diff = 0, spine_max_deg = 0, spine_mean_deg = 0, wrist_var_left = 0, wrist_var_right = 0;
};

// The published checks in order (pose, spine angle, motion) on a (F, J, 3) keypoint window, computed
// in float64. mean_pose has 3·J values. `diag` (optional) receives every statistic.
WindowVerdict filter_window(const torch::Tensor& keypoints, const std::vector<double>& mean_pose, const Skeleton& sk,
                            const WindowFilterOptions& opt, WindowDiagnostics* diag = nullptr);

// Clip filters for keypoint-only input. Of the published clip filters (which need 2D detections and
// video frames) this applies: minimum duration, missing-joint ratio and a still-clip test; people count,
// back-facing, sideways and shoulder-width filters cannot be computed from 3D keypoints alone.
struct ClipFilterOptions {
  bool enabled = true;
  double min_duration_s = 3.0;     // published: scenes shorter than 75 frames at 25 fps; the seed says 5 s
  double max_missing_ratio = 0.5;  // frames with a missing (non-finite) joint
  double still_wrist_var = 0.0014; // whole clip: both wrists' summed variance below this → still picture
};

enum class ClipVerdict : int { kPass = 0, kTooShort, kMissingJoints, kStill };
const char* clip_verdict_name(ClipVerdict v);  // "PASS", "too short", "missing joints", "still"

// poses: (n, J, 3) at `fps` (raw, before resampling).
ClipVerdict filter_clip(const torch::Tensor& poses, double fps, const Skeleton& sk, const ClipFilterOptions& opt);

}  // namespace ha2g::data
