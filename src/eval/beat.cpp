// Beat Consistency: change-rate curve, motion beats, alignment score, aggregation and sweep (see beat.h).
#include "eval/beat.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g::eval {

torch::Tensor angle_change_rate(const torch::Tensor& dir_vec, const Skeleton& sk, bool add_mean_dir_vec) {
  require(dir_vec.defined() && (dir_vec.dim() == 2 || dir_vec.dim() == 3), "beat consistency",
          "expected (B, T, pose_dim) or (T, pose_dim) direction vectors");
  require(dir_vec.size(-1) == sk.pose_dim(), "beat consistency",
          "pose dim " + std::to_string(dir_vec.size(-1)) + " does not match the " + sk.name + " skeleton (" +
              std::to_string(sk.pose_dim()) + ")");
  require(dir_vec.size(-2) >= 2, "beat consistency", "need at least 2 frames");
  require(!sk.change_angle.empty() && sk.change_angle.size() == sk.angle_pairs.size(), "beat consistency",
          "skeleton has no angle-change statistics");
  const bool batched = dir_vec.dim() == 3;
  auto v = dir_vec.detach().to(torch::kCPU, torch::kFloat64);
  if (!batched) v = v.unsqueeze(0);
  // The published block converts to numpy float64 when adding the (float64) mean direction vector.
  if (add_mean_dir_vec) v = v + torch::tensor(sk.mean_dir_vec, torch::kFloat64).view({1, 1, -1});
  auto angles = joint_angles(v, sk, 0.0);  // (B, T, P), clamp [−1, 1]
  const auto n_pairs = double(sk.change_angle.size());
  auto change = torch::tensor(sk.change_angle, torch::kFloat64);
  auto d = (angles.slice(1, 1) - angles.slice(1, 0, -1)).abs() / change / n_pairs;  // (B, T−1, P)
  auto rate = torch::cat({torch::zeros({v.size(0), 1}, torch::kFloat64), d.sum(-1)}, 1);
  return batched ? rate : rate.squeeze(0);
}

std::vector<int64_t> motion_beat_frames(const std::vector<double>& c, double threshold) {
  std::vector<int64_t> beats;
  const auto n = int64_t(c.size());
  for (int64_t t = 2; t + 1 < n; ++t) {
    const double x = c[size_t(t)], l = c[size_t(t - 1)], r = c[size_t(t + 1)];
    if (x < l && x < r && (l - x >= threshold || r - x >= threshold)) beats.push_back(t);
  }
  return beats;
}

std::vector<int64_t> motion_beat_frames(const torch::Tensor& curve, double threshold) {
  require(curve.dim() == 1, "beat consistency", "change-rate curve must be 1-D");
  auto c = curve.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  std::vector<double> v(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
  return motion_beat_frames(v, threshold);
}

double beat_alignment_sum(const std::vector<double>& onsets, const std::vector<double>& beats, double sigma) {
  if (onsets.empty() || beats.empty()) return 0.0;
  double s = 0;
  for (double a : onsets) {
    double best = std::numeric_limits<double>::infinity();
    for (double m : beats) best = std::min(best, (a - m) * (a - m));
    s += std::exp(-best / (2.0 * sigma * sigma));
  }
  return s;
}

bool BeatAccumulator::add(const std::vector<double>& onset_times, const std::vector<double>& beats, double sigma) {
  if (beats.empty()) {
    ++skipped_no_motion_beat;
    return false;
  }
  if (onset_times.empty()) {  // the published code would divide by zero here
    ++skipped_no_onset;
    return false;
  }
  const double s = beat_alignment_sum(onset_times, beats, sigma);
  const auto n = int64_t(onset_times.size());
  sum += s / double(n) * double(n);  // AverageMeter.update(val = s/n, n)
  onsets += n;
  ++samples;
  motion_beats += int64_t(beats.size());
  return true;
}

void BeatAccumulator::merge(const BeatAccumulator& o) {
  sum += o.sum;
  onsets += o.onsets;
  samples += o.samples;
  skipped_no_motion_beat += o.skipped_no_motion_beat;
  skipped_no_onset += o.skipped_no_onset;
  motion_beats += o.motion_beats;
}

std::vector<double> frames_to_times(const std::vector<int64_t>& frames, double fps) {
  std::vector<double> t;
  t.reserve(frames.size());
  for (int64_t f : frames) t.push_back(double(f) / fps);
  return t;
}

namespace {
void check_batch(const torch::Tensor& dir_vec, const std::vector<std::vector<double>>& onsets) {
  require(dir_vec.defined() && dir_vec.dim() == 3, "beat consistency", "expected (B, T, pose_dim) direction vectors");
  require(int64_t(onsets.size()) == dir_vec.size(0), "beat consistency",
          "onset lists (" + std::to_string(onsets.size()) + ") do not match the batch (" +
              std::to_string(dir_vec.size(0)) + ")");
}

std::vector<double> row(const torch::Tensor& rates, int64_t b) {
  auto r = rates[b].contiguous();
  return std::vector<double>(r.data_ptr<double>(), r.data_ptr<double>() + r.numel());
}
}  // namespace

void accumulate_bc(const torch::Tensor& dir_vec, const std::vector<std::vector<double>>& onsets, const Skeleton& sk,
                   const BeatOptions& opt, BeatAccumulator& acc) {
  check_batch(dir_vec, onsets);
  require(opt.sigma > 0 && opt.fps > 0, "beat consistency", "sigma and fps must be positive");
  auto rates = angle_change_rate(dir_vec, sk, opt.add_mean_dir_vec);
  for (int64_t b = 0; b < rates.size(0); ++b) {
    auto beats = frames_to_times(motion_beat_frames(row(rates, b), opt.threshold), opt.fps);
    acc.add(onsets[size_t(b)], beats, opt.sigma);
  }
}

std::vector<double> sweep_thresholds(double step, int n) {
  std::vector<double> t;
  for (int k = 1; k <= n; ++k) t.push_back(double(k) * step);  // k·step, not a running sum (no drift)
  return t;
}

BeatSweep::BeatSweep(std::vector<double> thresholds, double sigma, double fps) : sigma_(sigma), fps_(fps) {
  require(sigma > 0 && fps > 0, "beat consistency", "sigma and fps must be positive");
  for (double t : thresholds) points_.push_back({t, {}, {}});
}

void BeatSweep::add(const torch::Tensor& dir_vec, const std::vector<std::vector<double>>& onsets, const Skeleton& sk) {
  check_batch(dir_vec, onsets);
  for (int variant = 0; variant < 2; ++variant) {
    auto rates = angle_change_rate(dir_vec, sk, variant == 0);
    for (int64_t b = 0; b < rates.size(0); ++b) {
      auto curve = row(rates, b);
      for (auto& p : points_) {
        auto beats = frames_to_times(motion_beat_frames(curve, p.threshold), fps_);
        (variant == 0 ? p.with_mean : p.without_mean).add(onsets[size_t(b)], beats, sigma_);
      }
    }
  }
}

void write_sweep_csv(const std::string& path, const std::vector<SweepPoint>& points) {
  write_file_atomic(path, [&](std::ostream& os) {
    os << "threshold,bc_with_mean,bc_without_mean,samples_with_mean,samples_without_mean,onsets_with_mean,"
          "onsets_without_mean\n";
    char buf[256];
    for (const auto& p : points) {
      std::snprintf(buf, sizeof buf, "%.2f,%.6f,%.6f,%lld,%lld,%lld,%lld\n", p.threshold, p.with_mean.value(),
                    p.without_mean.value(), (long long)p.with_mean.samples, (long long)p.without_mean.samples,
                    (long long)p.with_mean.onsets, (long long)p.without_mean.onsets);
      os << buf;
    }
  });
}

LinePlot sweep_plot(const std::vector<SweepPoint>& points, const std::string& title) {
  LinePlot p;
  p.title = title.empty() ? "BC vs. motion-beat threshold" : title;
  p.x_label = "motion-beat threshold";
  p.y_label = "Beat Consistency (BC)";
  PlotSeries with{"angles + mean dir vec", {}, {}, false}, without{"angles without mean", {}, {}, true};
  for (const auto& pt : points) {
    with.x.push_back(pt.threshold);
    with.y.push_back(pt.with_mean.defined() ? pt.with_mean.value() : NAN);
    without.x.push_back(pt.threshold);
    without.y.push_back(pt.without_mean.defined() ? pt.without_mean.value() : NAN);
  }
  p.series = {with, without};
  return p;
}

}  // namespace ha2g::eval
