// Beat Consistency (BC) of seed §5 / DESIGN §9, §14: motion beats from the angle change rate normalised by
// MAAC, audio beats = onsets, score = mean over onsets of exp(−min_m (t_a − t_m)² / 2σ²); the published
// aggregation over windows and the threshold sweep (seed Fig. 1).
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "common/plot.h"
#include "skeleton/skeleton.h"

namespace ha2g::eval {

struct BeatOptions {
  double threshold = 0.03;   // minimum drop of the change rate to either neighbour at a motion beat
  double sigma = 0.1;        // seconds
  double fps = 15.0;         // motion frame rate (beat time = t / fps)
  // Angles on out + mean_dir_vec (the published BC block; default) or on the normalized vectors as given
  // (the variant the paper's reported numbers appear to use). DESIGN §12 "BC angles".
  bool add_mean_dir_vec = true;
};

// (B, T, pose_dim) or (T, pose_dim) normalized direction vectors (generator output, i.e. minus the mean) →
// (B, T) or (T,) float64 change rate: frame 0 is 0, frame t ≥ 1 is Σ_pairs |θ_t − θ_{t−1}| / MAAC / n_pairs,
// computed in float64 with the BC angle clamp [−1, 1]. Error on a wrong pose dim or fewer than 2 frames.
torch::Tensor angle_change_rate(const torch::Tensor& dir_vec, const Skeleton& sk, bool add_mean_dir_vec = true);

// Motion-beat frames of one change-rate curve: t ∈ [2, T−2] (published: 2..32 for T = 34) with
// c[t] < c[t−1], c[t] < c[t+1] and a drop ≥ threshold to either side.
std::vector<int64_t> motion_beat_frames(const torch::Tensor& curve, double threshold);
std::vector<int64_t> motion_beat_frames(const std::vector<double>& curve, double threshold);

// Σ over onsets of exp(−min_m (a − m)² / 2σ²) (no normalisation); 0 when either list is empty.
double beat_alignment_sum(const std::vector<double>& onset_times, const std::vector<double>& motion_beat_times,
                          double sigma);

// The published AverageMeter: a sample with no motion beat (or no onset) is skipped; otherwise its
// alignment sum goes to the numerator and its onset count to the denominator.
struct BeatAccumulator {
  double sum = 0;               // Σ alignment sums
  int64_t onsets = 0;           // Σ onset counts of the samples used
  int64_t samples = 0;          // samples used
  int64_t skipped_no_motion_beat = 0;
  int64_t skipped_no_onset = 0;
  int64_t motion_beats = 0;     // Σ motion beats of the samples used
  // Adds one sample; returns false when it was skipped.
  bool add(const std::vector<double>& onset_times, const std::vector<double>& motion_beat_times, double sigma);
  void merge(const BeatAccumulator& o);
  bool defined() const { return onsets > 0; }
  double value() const { return onsets > 0 ? sum / double(onsets) : 0.0; }  // BC (0 when undefined)
};

// BC of a batch of windows: `dir_vec` (B, T, pose_dim) normalized vectors, `onsets[b]` the onset times (s)
// of window b's audio (relative to the window start). Adds to `acc` (so callers aggregate over a data set).
void accumulate_bc(const torch::Tensor& dir_vec, const std::vector<std::vector<double>>& onsets,
                   const Skeleton& sk, const BeatOptions& opt, BeatAccumulator& acc);

// Frames → seconds.
std::vector<double> frames_to_times(const std::vector<int64_t>& frames, double fps);

// Threshold sweep (seed Fig. 1): thresholds k·step for k = 1..n (default 0.01..0.30), both angle variants.
struct SweepPoint {
  double threshold = 0;
  BeatAccumulator with_mean, without_mean;
};
std::vector<double> sweep_thresholds(double step = 0.01, int n = 30);

// Accumulates a batch into a sweep (curves computed once per variant, beats per threshold).
class BeatSweep {
 public:
  explicit BeatSweep(std::vector<double> thresholds = sweep_thresholds(), double sigma = 0.1, double fps = 15.0);
  void add(const torch::Tensor& dir_vec, const std::vector<std::vector<double>>& onsets, const Skeleton& sk);
  const std::vector<SweepPoint>& points() const { return points_; }

 private:
  std::vector<SweepPoint> points_;
  double sigma_, fps_;
};

// CSV "threshold,bc_with_mean,bc_without_mean,samples_with_mean,samples_without_mean,onsets_with_mean,
// onsets_without_mean" (atomic write).
void write_sweep_csv(const std::string& path, const std::vector<SweepPoint>& points);
// The sweep as a plot (both variants against the threshold; render/plot.h draws it). Thresholds where no
// sample had a motion beat are gaps, never zeros.
LinePlot sweep_plot(const std::vector<SweepPoint>& points, const std::string& title = "");

}  // namespace ha2g::eval
