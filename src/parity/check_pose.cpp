// Parity checkers for skeleton conversions (pose_convert) and the dataset window filters (motion_filter).
#include "parity/checks.h"
#include "audio/features.h"
#include "data/filters.h"
#include "skeleton/skeleton.h"

namespace ha2g::parity {

void check_pose_convert(const Fixture& f, Report& r) {
  const Skeleton& sk = skeleton_by_name(f.file.meta("dataset", "ted_expressive"));
  auto poses = f.in("poses");
  r.check_out(f, "dir_vec", keypoints_to_dir_vec(poses, sk), 1e-6);
  r.check_out(f, "dir_vec_flat_input", keypoints_to_dir_vec(poses.reshape({poses.size(0), -1}), sk), 1e-6);
  r.check_out(f, "dir_vec_batch", keypoints_to_dir_vec(f.in("poses_batch"), sk), 1e-6);
  // The published normalize subtracts a float64 numpy mean from float32 vectors (result float64).
  auto dv = keypoints_to_dir_vec(poses, sk);
  r.check_out(f, "normalized", normalize_dir_vec(dv.to(torch::kFloat64), sk), 1e-6);
  r.check_out(f, "joints", dir_vec_to_keypoints(f.in("dir_vec_raw"), sk), 1e-6);
  r.check_out(f, "joints_single", dir_vec_to_keypoints(f.in("dir_vec_single"), sk), 1e-6);
  r.check_out(f, "joints_batch", dir_vec_to_keypoints(f.in("dir_vec_batch"), sk), 1e-6);
  r.check_out(f, "resampled", resample_pose_seq(f.in("resample_src"), f.in("resample_duration").item<double>()), 1e-6);
  auto lens = f.in("spec_len_frames");
  auto got = torch::empty_like(lens);
  for (int64_t i = 0; i < lens.numel(); ++i)
    got[i] = spectrogram_length_from_motion_length(lens[i].item<int64_t>());
  r.check_out(f, "spec_len", got, 0);
}

// The published MotionPreprocessor verdicts on keypoint windows, plus the statistics behind them.
void check_motion_filter(const Fixture& f, Report& r) {
  const Skeleton& sk = skeleton_by_name(f.file.meta("dataset", "ted_expressive"));
  data::WindowFilterOptions opt;
  auto th = f.config.value("thresholds", nlohmann::json::object());
  opt.pose_diff_mean = th.value("pose_diff_mean", opt.pose_diff_mean);
  opt.spine_max_deg = th.value("spine_max_deg", opt.spine_max_deg);
  opt.spine_mean_deg = th.value("spine_mean_deg", opt.spine_mean_deg);
  opt.wrist_var = th.value("wrist_var", opt.wrist_var);
  const auto windows = f.in("windows");
  const int64_t n = windows.size(0);
  auto verdict = torch::empty({n}, torch::kInt64);
  auto diag = torch::empty({n, 5}, torch::kFloat64);
  for (int64_t i = 0; i < n; ++i) {
    data::WindowDiagnostics d;
    verdict[i] = int64_t(data::filter_window(windows[i], sk.mean_pose, sk, opt, &d));
    const double row[5] = {d.pose_diff, d.spine_max_deg, d.spine_mean_deg, d.wrist_var_left, d.wrist_var_right};
    for (int k = 0; k < 5; ++k) diag[i][k] = row[k];
  }
  r.check_out(f, "verdict", verdict, 0);
  r.check_out(f, "diagnostics", diag, 1e-9);
}

}  // namespace ha2g::parity
