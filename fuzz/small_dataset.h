// A tiny but complete dataset (small window geometry, a few records per split) written with the real
// DatasetWriter: seeds for fuzz_record / fuzz_lmdb and the raw material of the LMDB regression tests.
#pragma once
#include <torch/torch.h>

#include <string>

#include "data/store.h"
#include "skeleton/skeleton.h"

namespace ha2g::craft {

inline data::WindowGeometry small_geometry() {
  data::WindowGeometry g;
  g.n_poses = 4;
  g.window_frames = 5;
  g.stride = 2;
  g.audio_samples = 48;
  g.window_audio = 64;
  g.spec_frames = 3;
  g.window_spec = 4;
  g.n_mels = 8;
  return g;
}

inline data::WindowRecord small_record(const data::WindowGeometry& g, const Skeleton& sk, int64_t i, const Vocab& words) {
  data::WindowRecord r;
  r.dir_vec = torch::full({g.window_frames, sk.pose_dim()}, 0.01f * float(i));
  r.keypoints = torch::zeros({g.window_frames, sk.n_joints, 3});
  r.audio = torch::zeros({g.window_audio}, torch::kFloat16);
  r.mel = torch::full({g.n_mels, g.window_spec}, -40.0f).to(torch::kFloat16);
  r.vid = "v" + std::to_string(i % 2);
  r.clip = "clip" + std::to_string(i);
  r.clip_index = i;
  r.start_frame = 2 * i;
  r.end_frame = r.start_frame + g.window_frames;
  r.start_time = double(r.start_frame) / g.fps;
  r.end_time = double(r.end_frame) / g.fps;
  r.words = {{"hello", r.start_time, r.start_time + 0.1}, {"world", r.start_time + 0.12, r.start_time + 0.2}};
  r.word_slots = data::window_word_slots(r, g, words);
  r.speaker = 1;
  return r;
}

// Writes the dataset to `dir` (replaced) with `per_split` records in each split.
// Dataset metadata for small_geometry() windows of `sk`: the skeleton's means, fixed angle statistics; no
// words, speakers or counts (callers add theirs).
inline data::DatasetMeta small_meta(const Skeleton& sk) {
  data::DatasetMeta m;
  m.geometry = small_geometry();
  m.norm_mean_dir_vec = m.stats.mean_dir_vec = sk.mean_dir_vec;
  m.norm_mean_pose = m.stats.mean_pose = sk.mean_pose;
  m.stats.avg_angle.assign(sk.angle_pairs.size(), 0.5);
  m.stats.var_angle.assign(sk.angle_pairs.size(), 0.1);
  m.stats.change_angle.assign(sk.angle_pairs.size(), 0.01);
  return m;
}

inline void write_small_dataset(const std::string& dir, int per_split = 2, const std::string& skeleton = "ted_expressive") {
  const Skeleton& sk = skeleton_by_name(skeleton);
  data::DatasetMeta m = small_meta(sk);
  m.skeleton = skeleton;
  m.stats.n_frames = 10;
  m.stats.n_windows = per_split;
  for (const char* w : {"hello", "world"}) m.words.add(w);
  m.speakers.add("speaker");
  data::DatasetWriter w(dir, true, int64_t(64) << 20);
  for (int sp = 0; sp < data::kNumSplits; ++sp)
    for (int i = 0; i < per_split; ++i) w.add(sp, small_record(m.geometry, sk, i, m.words));
  w.finish(m);
}

}  // namespace ha2g::craft
