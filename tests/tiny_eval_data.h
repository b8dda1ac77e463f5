// Test data shared by the data, evaluation and user-study suites: click audio, a tiny dataset of validation
// windows written directly, and a small model config for it.
#pragma once
#include <torch/torch.h>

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

// TED-Expressive dataset metadata with the skeleton's published means and angle statistics (no words,
// speakers or counts: callers add theirs).
inline data::DatasetMeta ted_meta() {
  const Skeleton& sk = ted_expressive();
  data::DatasetMeta m;
  m.skeleton = sk.name;
  m.norm_mean_dir_vec = m.stats.mean_dir_vec = sk.mean_dir_vec;
  m.norm_mean_pose = m.stats.mean_pose = sk.mean_pose;
  m.stats.avg_angle = sk.avg_angle;
  m.stats.var_angle = sk.var_angle;
  m.stats.change_angle = sk.change_angle;
  return m;
}

// A tiny dataset written directly: `n_val` validation windows of random motion and click audio.
inline std::string tiny_dataset(const std::string& dir, int64_t n_val) {
  const auto& sk = ted_expressive();
  data::DatasetWriter w(dir, true);
  data::DatasetMeta meta = ted_meta();
  for (const char* word : {"hello", "world", "gesture"}) meta.words.add(word);
  meta.speakers.add("spk_a");
  meta.speakers.add("spk_b");
  const auto& g = meta.geometry;
  auto gen = at::detail::createCPUGenerator(11);
  for (int64_t i = 0; i < n_val; ++i) {
    data::WindowRecord r;
    r.dir_vec = (torch::randn({g.window_frames, sk.pose_dim()}, gen) * 0.1).to(torch::kFloat32);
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
    w.add(1, r);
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
