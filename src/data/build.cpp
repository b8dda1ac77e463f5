// Dataset builder: clips → filtered 42-frame windows in the LMDB store (see build.h).
#include "data/build.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "asr/transcribe.h"
#include "audio/features.h"
#include "audio/resample.h"
#include "audio/wav.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"
#include "data/clip_io.h"
#include "io/npy.h"
#include "motion/convert.h"

namespace ha2g::data {
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------- pieces

int64_t num_windows(int64_t n_frames, int64_t window, int64_t stride) {
  if (n_frames < window) return 0;
  return (n_frames - window) / stride + 1;
}

int split_of_clip(int64_t clip_index, const BuildOptions& opt) {
  const int64_t r = clip_index % opt.split_modulus;
  if (r == opt.val_remainder) return 1;
  if (r == opt.test_remainder) return 2;
  return 0;
}

std::vector<WindowRecord::Word> words_in_range(const std::vector<WindowRecord::Word>& words, double t0, double t1) {
  std::vector<WindowRecord::Word> out;
  for (const auto& w : words) {
    if (w.end <= t0) continue;
    if (w.start >= t1) break;
    out.push_back(w);
  }
  return out;
}

torch::Tensor slice_symmetric(const torch::Tensor& x, int64_t start, int64_t len) {
  const int64_t n = x.size(-1);
  require(n > 0 && start >= 0, "slice", "empty signal");
  if (start + len <= n) return x.narrow(-1, start, len).contiguous();
  std::vector<int64_t> idx(static_cast<size_t>(len));
  for (int64_t i = 0; i < len; ++i) {
    int64_t p = start + i, m = p % (2 * n);
    idx[size_t(i)] = m < n ? m : 2 * n - 1 - m;
  }
  return x.index_select(-1, torch::tensor(idx, torch::kInt64)).contiguous();
}

StatsAccumulator::StatsAccumulator(const Skeleton& sk)
    : sk_(sk),
      pose_sum_(size_t(3 * sk.n_joints), 0.0),
      dir_sum_(size_t(sk.pose_dim()), 0.0),
      a_sum_(sk.angle_pairs.size(), 0.0),
      a_sq_(sk.angle_pairs.size(), 0.0),
      a_change_(sk.angle_pairs.size(), 0.0) {}

void StatsAccumulator::add_frames(const torch::Tensor& kp0) {
  auto kp = kp0.to(torch::kFloat32).reshape({-1, sk_.n_joints, 3});
  auto ok = torch::isfinite(kp).flatten(1).all(1);
  kp = kp.index({ok});
  if (kp.size(0) == 0) return;
  // Sums in float64; the published means are numpy means over float32 arrays.
  auto ps = kp.to(torch::kFloat64).sum(0).flatten();
  auto ds = keypoints_to_dir_vec(kp, sk_).to(torch::kFloat64).sum(0).flatten();
  for (size_t i = 0; i < pose_sum_.size(); ++i) pose_sum_[i] += ps[int64_t(i)].item<double>();
  for (size_t i = 0; i < dir_sum_.size(); ++i) dir_sum_[i] += ds[int64_t(i)].item<double>();
  frames_ += kp.size(0);
}

void StatsAccumulator::add_window(const torch::Tensor& kp) {
  auto dv = keypoints_to_dir_vec(kp.to(torch::kFloat32), sk_).flatten(1);  // (34, 3B)
  auto a = joint_angles(dv, sk_, 0.0).to(torch::kFloat64).contiguous();   // (34, P)
  const int64_t n = a.size(0), P = a.size(1);
  const double* p = a.data_ptr<double>();
  for (int64_t f = 0; f < n; ++f)
    for (int64_t k = 0; k < P; ++k) {
      double v = p[f * P + k];
      a_sum_[size_t(k)] += v;
      a_sq_[size_t(k)] += v * v;
      if (f > 0) a_change_[size_t(k)] += std::abs(v - p[(f - 1) * P + k]);
    }
  angle_frames_ += n;
  change_n_ += n - 1;
  ++windows_;
}

Statistics StatsAccumulator::finish() const {
  require(frames_ > 0, "statistics", "the training split has no usable frames");
  Statistics s;
  for (double v : pose_sum_) s.mean_pose.push_back(v / double(frames_));
  for (double v : dir_sum_) s.mean_dir_vec.push_back(v / double(frames_));
  for (size_t k = 0; k < a_sum_.size(); ++k) {
    if (angle_frames_ == 0) {
      s.avg_angle.push_back(0);
      s.var_angle.push_back(0);
      s.change_angle.push_back(0);
      continue;
    }
    double m = a_sum_[k] / double(angle_frames_);
    s.avg_angle.push_back(m);
    s.var_angle.push_back(std::max(0.0, a_sq_[k] / double(angle_frames_) - m * m));
    s.change_angle.push_back(change_n_ > 0 ? a_change_[k] / double(change_n_) : 0.0);
  }
  s.n_frames = frames_;
  s.n_windows = windows_;
  return s;
}

// ---------------------------------------------------------------------------------------------- build

namespace {

struct PlannedWindow {
  int64_t start = 0;
  std::vector<WindowRecord::Word> words;
};

struct PlannedClip {
  size_t spec = 0;
  int64_t n_frames = 0;
  int split = 0;
  int64_t clip_index = 0;
  std::vector<PlannedWindow> windows;
};

// The clip's raw keypoints and their frame rate (`fps`): an .npy at the manifest's "fps", or a BVH /
// SMPL-X file at its own rate (or the manifest's, when given).
torch::Tensor load_keypoints(const ClipSpec& c, const std::string& dir, const Skeleton*& sk, const BuildOptions& opt,
                             double& fps, bool warn = false) {
  const std::string path = (fs::path(dir) / c.keypoints).string();
  fps = c.fps;
  if (motion::is_motion_file(path)) {
    if (!sk) sk = &skeleton_by_name(opt.skeleton.empty() ? "ted_expressive" : opt.skeleton);
    motion::SourceOptions so;
    so.bvh_map = opt.bvh_map;
    so.smplx_model = opt.smplx_model;
    so.source_fps = c.fps;
    so.fallback_fps = opt.geometry.fps;
    so.warn = warn;  // once per clip, in the first pass
    motion::KeypointClip kc = motion::load_motion_keypoints(path, *sk, so);
    fps = kc.fps;
    return kc.keypoints;
  }
  auto t = load_npy(path);
  require(t.is_floating_point(), path, "keypoints must be floating point");
  t = t.to(torch::kFloat32);
  if (t.dim() == 2 && t.size(1) % 3 == 0) t = t.reshape({t.size(0), t.size(1) / 3, 3});
  require(t.dim() == 3 && t.size(2) == 3, path, "keypoints must be (frames, joints, 3), got " + shape_str(t.sizes().vec()));
  if (!sk) {
    try {
      sk = opt.skeleton.empty() ? &skeleton_for_joints(t.size(1)) : &skeleton_by_name(opt.skeleton);
    } catch (const Error& e) {
      fail(path, e.detail());
    }
  }
  require(t.size(1) == sk->n_joints, path,
          "has " + std::to_string(t.size(1)) + " joints, the dataset's skeleton " + sk->name + " has " +
              std::to_string(sk->n_joints));
  require(t.size(0) > 0, path, "no frames");
  return t.contiguous();
}

std::vector<WindowRecord::Word> clip_words(const ClipSpec& c, const std::string& dir) {
  require(c.has_words(), (fs::path(dir) / "clips.jsonl").string() + ":" + std::to_string(c.line),
          "missing \"words\" (a TextGrid/JSON/TSV file or an inline array; or build with --words-from asr|align)");
  std::vector<WindowRecord::Word> w;
  if (c.inline_words) {
    w = c.words;
    for (auto& x : w) x.text = normalize_word(x.text);
  } else {
    w = load_words_file((fs::path(dir) / c.words_file).string());
  }
  const std::string where = c.inline_words ? "clip " + c.name : (fs::path(dir) / c.words_file).string();
  std::vector<WindowRecord::Word> out;
  for (auto& x : w) {
    require(std::isfinite(x.start) && std::isfinite(x.end) && x.end >= x.start, where,
            "word '" + x.text + "' has bad times");
    if (!x.text.empty()) out.push_back(std::move(x));
  }
  // get_words_in_time_range stops at the first word after the window: keep the list in time order.
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.start < b.start; });
  return out;
}

// --words-from asr|align: the clip's words from its 16 kHz audio; a summary per clip goes into `log`.
std::vector<WindowRecord::Word> clip_words_from_audio(const ClipSpec& c, const std::string& dir,
                                                      const std::vector<float>& audio16k, const BuildOptions& opt,
                                                      nlohmann::json& log) {
  asr::Transcript t;
  if (opt.words_from == "asr") {
    t = asr::recognize(audio16k, opt.asr, false);
  } else {
    require(!c.transcript.empty(), (fs::path(dir) / "clips.jsonl").string() + ":" + std::to_string(c.line),
            "--words-from align needs a \"transcript\" (a text file or the text)");
    const fs::path file = fs::path(dir) / c.transcript;
    std::error_code ec;
    const std::string text = fs::is_regular_file(file, ec) ? asr::read_transcript(file.string()) : c.transcript;
    t = asr::align(audio16k, asr::transcript_tokens(text), opt.asr, false);
  }
  for (const auto& w : t.warnings) std::fprintf(stderr, "warning: clip %s: %s\n", c.name.c_str(), w.c_str());
  log[c.name] = t.info();
  std::vector<WindowRecord::Word> out;
  for (const Word& w : t.model_words()) out.push_back({w.word, w.start, w.end});
  return out;
}

torch::Tensor normalize_dir_vec_with(const torch::Tensor& dv, const std::vector<double>& mean) {
  return (dv.to(torch::kFloat64) - torch::tensor(mean, torch::kFloat64)).to(torch::kFloat32).contiguous();
}

void count(nlohmann::json& j, const std::string& key, int64_t n = 1) {
  j[key] = j.value(key, int64_t(0)) + n;
}

}  // namespace

nlohmann::json build_dataset(const std::string& clips_dir, const std::string& out_dir, const BuildOptions& opt) {
  return build_dataset(read_manifest(clips_dir), clips_dir, out_dir, opt);
}

nlohmann::json build_dataset(const std::vector<ClipSpec>& specs, const std::string& clips_dir, const std::string& out_dir,
                             const BuildOptions& opt) {
  require(!specs.empty(), clips_dir, "no clips to build from");
  // Files outside the clips folder are allowed (a manifest may point into a shared corpus) but never
  // silently: they are listed in the report, or refused with clips_root_only.
  const std::vector<std::string> outside = paths_outside(specs, clips_dir);
  if (!outside.empty()) {
    std::string list;
    for (size_t i = 0; i < outside.size() && i < 3; ++i) list += (i ? "; " : "") + outside[i];
    if (outside.size() > 3) list += "; ... (" + std::to_string(outside.size()) + " in all)";
    require(!opt.clips_root_only, clips_dir,
            std::to_string(outside.size()) + " manifest path(s) lead outside the clips folder (--clips-root-only): " + list);
    if (opt.progress) std::fprintf(stderr, "build: note: %zu manifest path(s) outside %s: %s\n", outside.size(), clips_dir.c_str(), list.c_str());
  }
  const WindowGeometry& g = opt.geometry;
  require(opt.normalize_with == "skeleton" || opt.normalize_with == "dataset", "--normalize-with",
          "must be 'skeleton' or 'dataset'");
  require(opt.split_modulus > 0, "split", "modulus must be positive");
  const Resampler resampler = parse_resampler(opt.resampler, "--resampler");
  require(opt.words_from == "file" || opt.words_from == "asr" || opt.words_from == "align", "--words-from",
          "must be file, asr or align");
  require(opt.words_from == "file" || opt.geometry.sample_rate == 16000, "--words-from",
          "speech recognition needs the 16 kHz audio geometry");
  nlohmann::json words_log = nlohmann::json::object();  // per clip, with --words-from asr|align
  const Skeleton* sk = nullptr;

  nlohmann::json report{{"clips", {{"total", int64_t(specs.size())}}},
                        {"windows", {{"total", 0}}},
                        {"rejected_clips", nlohmann::json::object()},
                        {"rejected_windows", nlohmann::json::object()}};
  if (!outside.empty())
    report["clips_outside_root"] = {
        {"count", outside.size()},
        {"paths", std::vector<std::string>(outside.begin(), outside.begin() + long(std::min<size_t>(outside.size(), 20)))}};
  std::map<std::string, int64_t> clip_counter;  // clip index within its video

  // Pass A: raw keypoints → clip filters and the mean pose / dir vec of the training clips.
  std::vector<int> clip_ok(specs.size(), 0), clip_split(specs.size(), 0);
  std::vector<int64_t> clip_idx(specs.size(), 0);
  std::vector<double> clip_fps(specs.size(), 0.0);
  std::unique_ptr<StatsAccumulator> acc;
  {
    Progress prog("scan clips", int64_t(specs.size()), opt.progress);
    for (size_t i = 0; i < specs.size(); ++i) {
      const auto& c = specs[i];
      clip_idx[i] = clip_counter[c.video]++;
      clip_split[i] = c.split.empty() ? split_of_clip(clip_idx[i], opt) : c.split == "train" ? 0 : c.split == "val" ? 1 : 2;
      auto kp = load_keypoints(c, clips_dir, sk, opt, clip_fps[i], /*warn=*/true);
      if (!acc) acc = std::make_unique<StatsAccumulator>(*sk);
      ClipVerdict v = filter_clip(kp, clip_fps[i], *sk, opt.clip_filter);
      if (v != ClipVerdict::kPass) {
        count(report["rejected_clips"], clip_verdict_name(v));
      } else {
        clip_ok[i] = 1;
        if (clip_split[i] == 0) acc->add_frames(kp);
      }
      prog.step();
    }
    prog.finish();
  }
  DatasetMeta meta;
  meta.skeleton = sk->name;
  meta.geometry = g;
  if (opt.normalize_with == "dataset") {
    Statistics s = acc->finish();  // Error when no training frames
    meta.norm_mean_dir_vec = s.mean_dir_vec;
    meta.norm_mean_pose = s.mean_pose;
  } else {
    meta.norm_mean_dir_vec = sk->mean_dir_vec;
    meta.norm_mean_pose = sk->mean_pose;
  }

  // Pass B: resample, audio length check, windows, word and motion filters. Only window plans are kept;
  // the vocabulary (train, then val, then test) must be complete before records are written.
  std::vector<PlannedClip> plan;
  std::array<int64_t, kNumSplits> window_counts{0, 0, 0};
  {
    Progress prog("filter windows", int64_t(specs.size()), opt.progress);
    for (size_t i = 0; i < specs.size(); ++i) {
      prog.step();
      if (!clip_ok[i]) continue;
      const auto& c = specs[i];
      auto raw = load_keypoints(c, clips_dir, sk, opt, clip_fps[i]);
      const double duration = double(raw.size(0)) / clip_fps[i];
      auto kp = resample_pose_seq(raw, duration, g.fps);
      const int64_t K = kp.size(0);
      const std::vector<float> audio = load_clip_audio((fs::path(clips_dir) / c.audio).string(), g.sample_rate,
                                                       resampler, false);
      const int64_t n_audio = int64_t(audio.size());
      const int64_t spec_len = 1 + n_audio / MelOptions{}.hop_length;
      const int64_t expected = spectrogram_length_from_motion_length(K, g.fps);
      if (std::abs(spec_len - expected) > opt.max_spec_mismatch) {
        count(report["rejected_clips"], "audio length mismatch");
        continue;
      }
      auto words = opt.words_from == "file" ? clip_words(c, clips_dir)
                                            : clip_words_from_audio(c, clips_dir, audio, opt, words_log);
      if (words.empty()) {
        count(report["rejected_clips"], "no words");
        continue;
      }
      PlannedClip pc;
      pc.spec = i;
      pc.split = clip_split[i];
      pc.clip_index = clip_idx[i];
      const int64_t nw = num_windows(K, g.window_frames, g.stride);
      pc.n_frames = K;
      count(report["windows"], "total", nw);
      for (int64_t w = 0; w < nw; ++w) {
        const int64_t s = w * g.stride, e = s + g.window_frames;
        auto sw = words_in_range(words, double(s) / g.fps, double(e) / g.fps);
        if (int64_t(sw.size()) < opt.window_filter.min_words) {
          count(report["rejected_windows"], "no words");
          continue;
        }
        auto win = kp.narrow(0, s, g.window_frames);
        if (!torch::isfinite(win).all().item<bool>()) {
          count(report["rejected_windows"], "missing joints");
          continue;
        }
        WindowVerdict v = filter_window(win, meta.norm_mean_pose, *sk, opt.window_filter);
        if (v != WindowVerdict::kPass) {
          count(report["rejected_windows"], verdict_name(v));
          continue;
        }
        if (pc.split == 0) acc->add_window(win.narrow(0, 0, g.n_poses));
        pc.windows.push_back({s, std::move(sw)});
      }
      window_counts[size_t(pc.split)] += int64_t(pc.windows.size());
      if (!pc.windows.empty()) plan.push_back(std::move(pc));
    }
    prog.finish();
  }
  require(window_counts[0] > 0, clips_dir,
          "no training window passed the filters (report: " + report.dump() + ")");
  for (int sp = 0; sp < kNumSplits; ++sp)
    for (const auto& pc : plan)
      if (pc.split == sp)
        for (const auto& w : pc.windows) {
          for (const auto& x : w.words) meta.words.add(x.text);
          if (sp == 0) meta.speakers.add(specs[pc.spec].speaker);
        }
  meta.stats = acc->finish();

  // Pass C: audio, whole-clip log-mel and the records, in split order.
  DatasetWriter writer(out_dir, opt.overwrite, opt.map_size_bytes);
  {
    Progress prog("write records", window_counts[0] + window_counts[1] + window_counts[2], opt.progress);
    for (int sp = 0; sp < kNumSplits; ++sp)
      for (const auto& pc : plan) {
        if (pc.split != sp) continue;
        const auto& c = specs[pc.spec];
        double fps = 0;
        auto raw = load_keypoints(c, clips_dir, sk, opt, fps);
        auto kp = resample_pose_seq(raw, double(raw.size(0)) / fps, g.fps);
        auto dv = normalize_dir_vec_with(keypoints_to_dir_vec(kp, *sk).flatten(1), meta.norm_mean_dir_vec);
        auto audio_v = load_clip_audio((fs::path(clips_dir) / c.audio).string(), g.sample_rate, resampler,
                                       opt.audio_float16);
        auto audio = torch::from_blob(audio_v.data(), {int64_t(audio_v.size())}, torch::kFloat32).clone();
        auto mel = clip_log_mel(audio_v, g.sample_rate, g.n_mels);  // (128, S) float16
        const int64_t S = mel.size(1), NA = audio.size(0), K = pc.n_frames;
        auto audio_store = opt.audio_float16 ? audio.to(torch::kFloat16) : audio;
        for (const auto& w : pc.windows) {
          WindowRecord r;
          r.dir_vec = dv.narrow(0, w.start, g.window_frames).contiguous();
          r.keypoints = kp.narrow(0, w.start, g.window_frames).contiguous();
          // Spectrogram / audio slices start proportionally to the frame index (published builder).
          const int64_t ms = int64_t(std::floor(double(w.start) / double(K) * double(S)));
          const int64_t as = int64_t(std::floor(double(w.start) / double(K) * double(NA)));
          r.mel = slice_symmetric(mel, ms, g.window_spec);
          r.audio = slice_symmetric(audio_store, as, g.window_audio);
          r.vid = c.video;
          r.clip = c.name;
          r.clip_index = pc.clip_index;
          r.start_frame = w.start;
          r.end_frame = w.start + g.window_frames;
          r.start_time = double(w.start) / g.fps;
          r.end_time = double(w.start + g.window_frames) / g.fps;
          r.words = w.words;
          r.word_slots = window_word_slots(r, g, meta.words);
          r.speaker = meta.speakers.index(c.speaker);
          writer.add(sp, r);
          prog.step();
        }
      }
    prog.finish();
  }
  nlohmann::json per_split;
  for (int sp = 0; sp < kNumSplits; ++sp) per_split[kSplitNames[sp]] = window_counts[size_t(sp)];
  report["windows"]["stored"] = per_split;
  int64_t clips_used[kNumSplits] = {0, 0, 0};
  for (const auto& pc : plan) ++clips_used[pc.split];
  report["clips"]["used"] = {{"train", clips_used[0]}, {"val", clips_used[1]}, {"test", clips_used[2]}};
  report["filters_applied"] = {
      {"clip", opt.clip_filter.enabled ? nlohmann::json{"min duration", "missing joints", "still (wrist variance)",
                                                        "audio length mismatch", "no words"}
                                       : nlohmann::json{"audio length mismatch", "no words"}},
      {"window", opt.window_filter.enabled ? nlohmann::json{"words >= 2", "missing joints", "pose", "spine angle", "motion"}
                                           : nlohmann::json{"words >= 2", "missing joints"}},
      {"not_applicable", {"people count", "back-facing", "sideways", "shoulder width", "still picture (pixels)"}}};
  if (opt.words_from != "file") report["words_from"] = {{"mode", opt.words_from}, {"clips", words_log}};
  report["options"] = {{"normalize_with", opt.normalize_with},
                       {"words_from", opt.words_from},
                       {"clips_root_only", opt.clips_root_only},
                       {"audio_float16", opt.audio_float16},
                       {"resampler", opt.resampler},
                       {"window_filter", {{"pose_diff_mean", opt.window_filter.pose_diff_mean},
                                          {"spine_max_deg", opt.window_filter.spine_max_deg},
                                          {"spine_mean_deg", opt.window_filter.spine_mean_deg},
                                          {"wrist_var", opt.window_filter.wrist_var},
                                          {"min_words", opt.window_filter.min_words},
                                          {"enabled", opt.window_filter.enabled}}},
                       {"clip_filter", {{"min_duration_s", opt.clip_filter.min_duration_s},
                                        {"max_missing_ratio", opt.clip_filter.max_missing_ratio},
                                        {"still_wrist_var", opt.clip_filter.still_wrist_var},
                                        {"enabled", opt.clip_filter.enabled}}}};
  meta.build_report = report;
  writer.finish(meta);
  return report;
}

}  // namespace ha2g::data
