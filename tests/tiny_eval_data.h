// Test data shared by the data, evaluation, FGD-network and user-study suites: click audio, a tiny dataset
// written directly (no synthesis, no build) on either skeleton, and a small model config for it.
#pragma once
#include <torch/torch.h>

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <string>
#include <vector>

#include "data/store.h"
#include "model/config.h"
#include "skeleton/skeleton.h"

namespace ha2g::test {

// Clicks (10 ms decaying 1 kHz bursts) at the given times, 16 kHz mono.
inline std::vector<float> click_track(const std::vector<double>& times, double duration_s) {
  std::vector<float> y(static_cast<size_t>(duration_s * 16000), 0.0f);
  for (double t : times) {
    const auto start = int64_t(std::llround(t * 16000));
    for (int64_t i = 0; i < 160 && start + i < int64_t(y.size()); ++i)
      if (start + i >= 0) y[size_t(start + i)] += float(0.8 * std::exp(-double(i) / 40.0) * std::sin(2 * M_PI * 1000 * i / 16000.0));
  }
  return y;
}

// Dataset metadata carrying `sk`'s tables (mean pose and direction vectors, angle statistics), no vocabularies.
inline data::DatasetMeta skeleton_meta(const Skeleton& sk) {
  data::DatasetMeta meta;
  meta.skeleton = sk.name;
  meta.norm_mean_dir_vec = sk.mean_dir_vec;
  meta.norm_mean_pose = sk.mean_pose;
  meta.stats.mean_dir_vec = sk.mean_dir_vec;
  meta.stats.mean_pose = sk.mean_pose;
  meta.stats.avg_angle = sk.avg_angle;
  meta.stats.var_angle = sk.var_angle;
  meta.stats.change_angle = sk.change_angle;
  return meta;
}

// TED-Expressive metadata with the skeleton's published means and angle statistics.
inline data::DatasetMeta ted_meta() { return skeleton_meta(ted_expressive()); }

// `n_val` validation and `n_train` training windows of `sk` with click audio. Motion: random noise (σ 0.1), or
// with `smooth` one sine per window (0.3–1 Hz, random phase) spread over the coordinates with fixed amplitudes
// (≤ 0.3) and phase offsets: what an autoencoder can learn.
inline std::string tiny_dataset(const std::string& dir, int64_t n_val, const Skeleton& sk = ted_expressive(),
                                int64_t n_train = 0, bool smooth = false) {
  data::DatasetWriter w(dir, true);
  data::DatasetMeta meta = skeleton_meta(sk);
  for (const char* word : {"hello", "world", "gesture"}) meta.words.add(word);
  meta.speakers.add("spk_a");
  meta.speakers.add("spk_b");
  const auto& g = meta.geometry;
  auto gen = at::detail::createCPUGenerator(11);
  // Smooth motion: every coordinate swings with its own amplitude and phase offset (the same in every
  // window), at a frequency and phase drawn per window: two numbers per window to encode.
  auto shape_gen = at::detail::createCPUGenerator(12);
  auto amp = torch::rand({1, sk.pose_dim()}, shape_gen, torch::kFloat64) * 0.3;
  auto offset = torch::rand({1, sk.pose_dim()}, shape_gen, torch::kFloat64) * 2 * M_PI;
  for (int64_t i = 0; i < n_val + n_train; ++i) {
    data::WindowRecord r;
    if (smooth) {
      auto t = torch::arange(g.window_frames, torch::kFloat64).unsqueeze(1) / g.fps;
      const double f = 0.3 + 0.7 * torch::rand({1}, gen, torch::kFloat64).item<double>();
      const double ph = 2 * M_PI * torch::rand({1}, gen, torch::kFloat64).item<double>();
      r.dir_vec = (amp * torch::sin(2 * M_PI * f * t + ph + offset)).to(torch::kFloat32);
    } else {
      r.dir_vec = (torch::randn({g.window_frames, sk.pose_dim()}, gen) * 0.1).to(torch::kFloat32);
    }
    r.keypoints = torch::zeros({g.window_frames, sk.n_joints, 3});
    auto clicks = click_track({0.3 + 0.1 * double(i % 5), 1.1, 2.0}, double(g.window_audio) / 16000.0);
    r.audio = torch::tensor(clicks).narrow(0, 0, g.window_audio).to(torch::kFloat16);
    r.mel = (torch::rand({g.n_mels, g.window_spec}, gen) * -80.0).to(torch::kFloat16);
    r.word_slots = torch::randint(0, meta.words.size(), {g.n_poses}, gen, torch::TensorOptions().dtype(torch::kInt64));
    r.speaker = 1 + i % 2;
    r.vid = r.speaker == 1 ? "spk_a" : "spk_b";
    r.clip = "clip" + std::to_string(i);
    r.clip_index = 8;
    r.start_frame = 0;
    r.end_frame = g.window_frames;
    r.start_time = 0;
    r.end_time = double(g.window_frames) / g.fps;
    r.words = {{"hello", 0.1, 0.4}, {"world", 0.5, 0.9}};
    w.add(i < n_val ? 1 : 0, r);
  }
  w.finish(meta);
  return dir;
}

// A small model for the tiny dataset, and fast evaluation settings (batches of 8, seed 5).
inline ModelConfig tiny_config(const data::Dataset& ds, int64_t n_layers) {
  ModelConfig cfg;
  cfg.hidden_size = 8;
  cfg.n_layers = n_layers;
  cfg.n_words = ds.meta().words.size();
  cfg.n_speakers = ds.meta().speakers.size();
  return cfg;
}
}  // namespace ha2g::test
