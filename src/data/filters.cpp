// Dataset window and clip filters (see filters.h).
#include "data/filters.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace ha2g::data {

const char* verdict_name(WindowVerdict v) {
  switch (v) {
    case WindowVerdict::kPass: return "PASS";
    case WindowVerdict::kPose: return "pose";
    case WindowVerdict::kSpineAngle: return "spine angle";
    case WindowVerdict::kMotion: return "motion";
  }
  return "?";
}

const char* clip_verdict_name(ClipVerdict v) {
  switch (v) {
    case ClipVerdict::kPass: return "PASS";
    case ClipVerdict::kTooShort: return "too short";
    case ClipVerdict::kMissingJoints: return "missing joints";
    case ClipVerdict::kStill: return "still";
  }
  return "?";
}

namespace {

torch::Tensor as_frames(const torch::Tensor& kp, const Skeleton& sk, const char* where) {
  require(kp.dim() == 3 && kp.size(1) == sk.n_joints && kp.size(2) == 3, where,
          "expected keypoints (frames, " + std::to_string(sk.n_joints) + ", 3), got " + shape_str(kp.sizes().vec()));
  require(kp.size(0) > 0, where, "empty keypoint sequence");
  return kp.to(torch::kFloat64).contiguous();
}

// Σ over x, y, z of the population variance over frames of joint j (np.sum(np.var(x[:, j], axis=0))).
double joint_variance(const double* p, int64_t n, int64_t J, int j) {
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    double mean = 0;
    for (int64_t f = 0; f < n; ++f) mean += p[(f * J + j) * 3 + c];
    mean /= double(n);
    double var = 0;
    for (int64_t f = 0; f < n; ++f) {
      double d = p[(f * J + j) * 3 + c] - mean;
      var += d * d;
    }
    total += var / double(n);
  }
  return total;
}

}  // namespace

WindowVerdict filter_window(const torch::Tensor& keypoints, const std::vector<double>& mean_pose, const Skeleton& sk,
                            const WindowFilterOptions& opt, WindowDiagnostics* diag) {
  const auto kp = as_frames(keypoints, sk, "motion filter");
  const int64_t n = kp.size(0), J = sk.n_joints;
  require(int64_t(mean_pose.size()) == 3 * J, "motion filter", "mean pose has the wrong size");
  const double* p = kp.data_ptr<double>();
  WindowDiagnostics d;

  double s = 0;
  for (int64_t f = 0; f < n; ++f)
    for (int64_t k = 0; k < 3 * J; ++k) s += std::abs(p[f * 3 * J + k] - mean_pose[size_t(k)]);
  d.pose_diff = s / double(n * 3 * J);

  // Angle between the spine (joint 1 − joint 0) and straight up, (0, −1, 0) with y pointing down.
  double amax = -1, asum = 0;
  for (int64_t f = 0; f < n; ++f) {
    const double* a = p + f * 3 * J;
    double v[3] = {a[3] - a[0], a[4] - a[1], a[5] - a[2]};
    double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double c = norm > 0 ? -v[1] / norm : 0.0;  // a zero spine counts as 90° (numpy would give NaN)
    double ang = std::acos(std::clamp(c, -1.0, 1.0));
    amax = std::max(amax, ang);
    asum += ang;
  }
  d.spine_max_deg = amax * 180.0 / M_PI;
  d.spine_mean_deg = (asum / double(n)) * 180.0 / M_PI;

  d.wrist_var_left = joint_variance(p, n, J, sk.wrist_joints[0]);
  d.wrist_var_right = joint_variance(p, n, J, sk.wrist_joints[1]);
  if (diag) *diag = d;

  if (!opt.enabled) return WindowVerdict::kPass;
  if (d.pose_diff < opt.pose_diff_mean) return WindowVerdict::kPose;
  if (d.spine_max_deg > opt.spine_max_deg || d.spine_mean_deg > opt.spine_mean_deg) return WindowVerdict::kSpineAngle;
  if (d.wrist_var_left < opt.wrist_var && d.wrist_var_right < opt.wrist_var) return WindowVerdict::kMotion;
  return WindowVerdict::kPass;
}

ClipVerdict filter_clip(const torch::Tensor& poses, double fps, const Skeleton& sk, const ClipFilterOptions& opt) {
  const auto kp = as_frames(poses, sk, "clip filter");
  if (!opt.enabled) return ClipVerdict::kPass;
  const int64_t n = kp.size(0), J = sk.n_joints;
  if (double(n) / fps < opt.min_duration_s) return ClipVerdict::kTooShort;
  const double* p = kp.data_ptr<double>();
  int64_t missing = 0;
  for (int64_t f = 0; f < n; ++f) {
    bool bad = false;
    for (int64_t k = 0; k < 3 * J && !bad; ++k) bad = !std::isfinite(p[f * 3 * J + k]);
    missing += bad;
  }
  if (double(missing) / double(n) > opt.max_missing_ratio) return ClipVerdict::kMissingJoints;
  // The still test uses the frames that are complete.
  std::vector<double> good;
  good.reserve(size_t((n - missing) * 3 * J));
  for (int64_t f = 0; f < n; ++f) {
    bool bad = false;
    for (int64_t k = 0; k < 3 * J && !bad; ++k) bad = !std::isfinite(p[f * 3 * J + k]);
    if (!bad) good.insert(good.end(), p + f * 3 * J, p + (f + 1) * 3 * J);
  }
  const int64_t ng = n - missing;
  if (ng == 0) return ClipVerdict::kMissingJoints;
  if (joint_variance(good.data(), ng, J, sk.wrist_joints[0]) < opt.still_wrist_var &&
      joint_variance(good.data(), ng, J, sk.wrist_joints[1]) < opt.still_wrist_var)
    return ClipVerdict::kStill;
  return ClipVerdict::kPass;
}

}  // namespace ha2g::data
