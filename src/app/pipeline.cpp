// The generate/say pipeline (see pipeline.h).
#include "app/pipeline.h"

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "app/words.h"
#include "audio/features.h"
#include "common/runtime.h"
#include "infer/generate_baseline.h"
#include "media/video_input.h"
#include "motion/convert.h"
#include "render/bvh.h"
#include "render/motion_stream.h"
#include "render/video.h"
#include "skeleton/skeleton.h"

namespace ha2g {
namespace {

// Resolves --speaker: "random", an integer, or a name from the model's speaker vocabulary.
int64_t resolve_speaker(const std::string& s, const ModelFileInfo& info, int64_t n_speakers) {
  if (s.empty() || s == "random") return -1;
  char* end = nullptr;
  long long v = std::strtoll(s.c_str(), &end, 10);
  if (end && *end == '\0') {
    require(v >= 0 && v < n_speakers, "--speaker",
            "speaker id " + s + " is out of range: this model has ids 0.." + std::to_string(n_speakers - 1) +
                " (row 0 is untrained; use 1.." + std::to_string(n_speakers - 1) + " or random)");
    return v;
  }
  for (size_t i = 0; i < info.speakers.size(); ++i)
    if (info.speakers[i] == s) return int64_t(i);
  fail("--speaker", "unknown speaker '" + s + "' (give an id 1.." + std::to_string(n_speakers - 1) +
                        ", a name from the model's speaker list, or random)");
}

// Seed poses → (n_pre, pose_dim) normalized vectors: the last n_pre frames of the file.
torch::Tensor load_seed_poses(const std::string& path, const Skeleton& sk, int64_t n_pre) {
  Motion m = load_motion(path);
  require(m.skeleton == &sk, path, "seed poses are for skeleton " + m.skeleton->name + ", the model uses " + sk.name);
  torch::Tensor n = m.normalized.defined()
                        ? m.normalized
                        : normalize_dir_vec(keypoints_to_dir_vec(m.keypoints, sk).reshape({m.n_frames(), -1}), sk);
  require(n.size(0) >= 1, path, "no frames");
  // Fewer frames than needed: repeat the first one in front (a single pose seeds a still start).
  if (n.size(0) < n_pre) n = torch::cat({n.slice(0, 0, 1).expand({n_pre - n.size(0), n.size(1)}), n});
  return n.slice(0, n.size(0) - n_pre, n.size(0)).contiguous();
}

bool has_format(const std::vector<std::string>& f, const char* x) {
  return std::find(f.begin(), f.end(), x) != f.end();
}

}  // namespace

std::vector<std::string> parse_formats(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" "));
    item.erase(item.find_last_not_of(" ") + 1);
    if (item.empty()) continue;
    require(item == "json" || item == "npy" || item == "bvh" || item == "mp4", "--formats",
            "unknown format '" + item + "' (expected json, npy, bvh, mp4)");
    if (!has_format(out, item.c_str())) out.push_back(item);
  }
  require(!out.empty(), "--formats", "no output format given");
  return out;
}

namespace {
void summarize(PipelineReport& rep, std::chrono::steady_clock::time_point t0) {
  const GenerateResult& r = rep.result;
  rep.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.1f s of speech -> %lld frames in %.2f s (%.1fx real time; %.2f s with outputs)",
                r.audio_seconds, (long long)r.n_frames, r.compute_seconds,
                r.audio_seconds / std::max(r.compute_seconds, 1e-9), rep.total_seconds);
  rep.summary = buf;
}

void warn(PipelineReport& rep, const std::string& w) {
  std::fprintf(stderr, "warning: %s\n", w.c_str());
  rep.warnings.push_back(w);
}
}  // namespace

PipelineModel load_pipeline_model(const std::string& path, const std::string& device) {
  PipelineModel pm;
  pm.path = path.empty() ? default_model_path() : path;
  pm.device = device;
  if (model_file_kind(pm.path) == ModelKind::kHierarchy) {
    pm.loaded = load_model_file(pm.path, parse_device(device));
    pm.loaded.model->eval();
    // Generation only reads the model; what the sharing frees goes back to the system at once (a server
    // holds the model for its lifetime).
    if (pm.loaded.model->share_equal_embeddings() > 0) ::malloc_trim(0);
  } else {
    pm.baseline = load_baseline_file(pm.path, parse_device(device));
    pm.baseline.model->eval();
  }
  return pm;
}

int64_t PipelineModel::n_parameters() const {
  int64_t n = 0;
  for (const auto& t : is_baseline() ? baseline.model->parameters() : loaded.model->parameters()) n += t.numel();
  return n;
}

namespace {
// Fails on no samples, an unwritable output folder, a bad format or a side-by-side source without a
// picture before any work.
void check_pipeline_inputs(const std::vector<float>* samples_16k, const PipelineOptions& opt) {
  if (samples_16k) require(!samples_16k->empty(), "audio", "no samples");
  if (!opt.side_by_side.video.empty()) media::VideoReader(opt.side_by_side.video, opt.height);
  ensure_dir(opt.out_dir);
  for (const auto& f : opt.formats) parse_formats(f);
  // The character of --bvh-skeleton and its joint map, too (the BVH writer reads them again: a small file).
  if (!opt.bvh_skeleton.empty()) {
    require(has_format(opt.formats, "bvh"), "--bvh-skeleton", "needs bvh among --formats");
    const motion::BvhRetargeter check(opt.bvh_skeleton, opt.bvh_map);
    (void)check;
  }
}
}  // namespace

PipelineReport run_pipeline(const std::vector<float>& samples_16k, const std::vector<Word>& words,
                            const nlohmann::json& audio_info, const PipelineOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  check_pipeline_inputs(&samples_16k, opt);  // before loading the model
  PipelineReport rep =
      run_pipeline(load_pipeline_model(opt.model_path, opt.device), samples_16k, words, audio_info, opt);
  summarize(rep, t0);  // the total includes loading the model
  return rep;
}

namespace {
// The speech of a run: samples in memory, or a file read as a stream (run_pipeline_streamed).
struct PipelineSpeech {
  const std::vector<float>* samples = nullptr;
  const media::AudioInput* input = nullptr;
};

PipelineReport run_pipeline_on(const PipelineModel& pm, const PipelineSpeech& speech, const std::vector<Word>& words,
                               const nlohmann::json& audio_info_in, const PipelineOptions& opt,
                               const FrameCallback& on_frames) {
  const auto t0 = std::chrono::steady_clock::now();
  PipelineReport rep;
  check_pipeline_inputs(speech.samples, opt);
  nlohmann::json audio_info = audio_info_in;
  // A streamed file's "audio" block: what its decoder says, with the caller's fields.
  auto describe_input = [&](const AudioStreamInfo& ai) {
    nlohmann::json j = media::audio_input_json(*speech.input, ai);
    j.update(audio_info_in);
    audio_info = j;
  };
  // Baselines read the samples whole (some take the waveform).
  std::vector<float> loaded;
  const std::vector<float>* samples = speech.samples;
  if (!samples && pm.is_baseline()) {
    AudioStreamInfo ai;
    loaded = media::load_audio_input(*speech.input, &ai);
    describe_input(ai);
    samples = &loaded;
  }

  const std::string& model_path = pm.path;
  const ModelFileInfo& info = pm.info();
  ModelConfig cfg = pm.config();
  for (const auto& q : opt.quirk_overrides) apply_config_override(cfg, "quirks." + q, "--quirk");
  const Skeleton& sk = config_skeleton(cfg);

  // gestures.json / .npy / .bvh are written as the frames come (MotionFileStream); gestures.mp4 needs the
  // keypoints of every frame for its framing, so they are collected when it is asked for. Nothing else of
  // the output is kept (unless opt.keep_result), so memory does not grow with the length of the input.
  const auto out_path = [&](const char* f) {
    return has_format(opt.formats, f) ? (std::filesystem::path(opt.out_dir) / (std::string("gestures.") + f)).string()
                                      : std::string();
  };
  std::optional<motion::BvhRetargeter> character;
  if (!opt.bvh_skeleton.empty() && has_format(opt.formats, "bvh")) character.emplace(opt.bvh_skeleton, opt.bvh_map);
  MotionStreamFiles files;
  files.json = out_path("json");
  files.npy = out_path("npy");
  files.bvh = out_path("bvh");
  files.bvh_character = character ? &*character : nullptr;
  const double fps = double(cfg.motion_resampling_framerate);
  std::optional<MotionFileStream> stream;
  if (!files.json.empty() || !files.npy.empty() || !files.bvh.empty())
    stream.emplace(files, sk, fps, opt.bone_lengths);
  const bool video = has_format(opt.formats, "mp4");
  torch::Tensor video_keypoints;  // (T, J, 3) for gestures.mp4
  const auto write_frames = [&](const FrameBlock& b) {
    if (stream) stream->append(b.normalized, b.total_frames);
    if (video) {
      if (!video_keypoints.defined()) video_keypoints = torch::empty({b.total_frames, sk.n_joints, 3});
      video_keypoints.narrow(0, b.first, b.normalized.size(0))
          .copy_(motion_from_normalized(b.normalized, sk, fps, opt.bone_lengths).keypoints);
    }
    if (on_frames) on_frames(b);
  };

  GenerateOptions g;
  g.quirks = cfg.quirks;
  g.speaker = resolve_speaker(opt.speaker, info, std::max<int64_t>(cfg.n_speakers, 1));
  g.seed = opt.seed;
  g.trim_to_audio = opt.trim_to_audio;
  g.progress = opt.progress;
  g.on_frames = write_frames;
  g.keep_output = opt.keep_result;
  if (!opt.seed_poses_path.empty()) g.seed_poses = load_seed_poses(opt.seed_poses_path, sk, cfg.n_pre_poses);
  g.words = words;
  g.word_index = make_word_index(info.words);
  if (!words.empty() && info.words.empty()) warn(rep, "the model has no word vocabulary; the transcript is not used");

  if (pm.is_baseline()) {
    BaselineModel model = pm.baseline.model;  // a handle to the same module
    rep.result = generate_baseline_from_audio(model, *samples, g);
  } else if (samples) {
    HA2GModel model = pm.loaded.model;
    rep.result = generate_from_audio(model, *samples, g);
  } else {
    HA2GModel model = pm.loaded.model;
    const std::unique_ptr<AudioReader> reader = media::open_audio_input(*speech.input);
    rep.result = generate_from_stream(model, [&](float* d, int64_t n) { return reader->read(d, n); }, g);
    media::print_reader_warnings(*speech.input, reader->info());
    describe_input(reader->info());
  }
  const GenerateResult& r = rep.result;
  const double duration = r.audio_seconds;
  for (const auto& w : words) {
    if (w.start >= duration) {
      // Words past the end of the audio cannot land in any window; say so once and carry on.
      char b[512];
      std::snprintf(b, sizeof b, "words: '%s' starts at %.2f s, after the end of the audio (%.2f s); ignored",
                    w.word.c_str(), w.start, duration);
      warn(rep, b);
      break;
    }
  }

  Motion m;  // what gestures.json's metadata says, and for gestures.mp4 the keypoints
  m.skeleton = &sk;
  m.fps = fps;
  nlohmann::json quirks = nlohmann::json::object();
  {
    nlohmann::json cj = config_to_json(cfg);
    if (cj.contains("quirks")) quirks = cj["quirks"];
  }
  m.info["model"] = {{"file", model_path},
                     {"hint", info.hint},
                     {"method", method_name(cfg.model)},
                     {"name", cfg.name},
                     {"dataset", cfg.dataset},
                     {"hidden_size", cfg.hidden_size},
                     {"n_layers", cfg.n_layers}};
  m.info["settings"] = {{"speaker", r.speaker},
                        {"speaker_name", r.speaker < int64_t(info.speakers.size()) ? info.speakers[size_t(r.speaker)] : ""},
                        {"seed", opt.seed},
                        {"seed_poses", opt.seed_poses_path},
                        {"n_chunks", r.plan.n_chunks},
                        {"trim_to_audio", opt.trim_to_audio},
                        {"bone_lengths", bone_lengths_name(opt.bone_lengths)},
                        {"n_words", words.size()},
                        {"device", pm.device},
                        {"quirks", quirks}};
  if (!opt.words_info.is_null()) m.info["settings"]["words"] = opt.words_info;
  m.info["audio"] = audio_info;
  m.info["audio"]["seconds"] = duration;

  if (stream) rep.written = stream->finish(m.info);
  if (video) {
    m.keypoints = video_keypoints;
    if (samples) {
      rep.written.push_back(write_pipeline_output("mp4", opt.out_dir, m, *samples, opt));
    } else {
      // The soundtrack: the source decoded again.
      std::shared_ptr<AudioReader> reader = media::open_audio_input(*speech.input);
      rep.written.push_back(write_pipeline_output(
          "mp4", opt.out_dir, m, AudioSource([reader](float* d, int64_t n) { return reader->read(d, n); }), opt));
    }
  }
  summarize(rep, t0);
  return rep;
}
}  // namespace

PipelineReport run_pipeline(const PipelineModel& pm, const std::vector<float>& samples_16k,
                            const std::vector<Word>& words, const nlohmann::json& audio_info,
                            const PipelineOptions& opt, const FrameCallback& on_frames) {
  PipelineSpeech s;
  s.samples = &samples_16k;
  return run_pipeline_on(pm, s, words, audio_info, opt, on_frames);
}

PipelineReport run_pipeline_streamed(const media::AudioInput& input, const std::vector<Word>& words,
                                     const nlohmann::json& audio_info, const PipelineOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  check_pipeline_inputs(nullptr, opt);  // before loading the model
  PipelineSpeech s;
  s.input = &input;
  PipelineReport rep =
      run_pipeline_on(load_pipeline_model(opt.model_path, opt.device), s, words, audio_info, opt, {});
  summarize(rep, t0);  // the total includes loading the model
  return rep;
}

std::string write_pipeline_output(const std::string& format, const std::string& out_dir, const Motion& m,
                                  const std::vector<float>& samples_16k, const PipelineOptions& opt) {
  return write_pipeline_output(format, out_dir, m, audio_from_buffer(samples_16k.data(), int64_t(samples_16k.size())),
                               opt);
}

std::string write_pipeline_output(const std::string& format, const std::string& out_dir, const Motion& m,
                                  const AudioSource& audio, const PipelineOptions& opt) {
  const std::string path = (std::filesystem::path(out_dir) / ("gestures." + format)).string();
  if (format == "json") {
    write_motion_json(path, m);
  } else if (format == "npy") {
    write_motion_npy(path, m);
  } else if (format == "bvh") {
    if (!opt.bvh_skeleton.empty())
      motion::BvhRetargeter(opt.bvh_skeleton, opt.bvh_map).write(path, m.keypoints, *m.skeleton, m.fps);
    else
      write_bvh(path, m);
  } else if (format == "mp4") {
    DrawOptions d;
    d.width = opt.width;
    d.height = opt.height;
    VideoOptions v;
    v.codec = opt.codec;
    // `audio` is at the models' front-end rate (MelOptions' default, 16 kHz).
    if (opt.side_by_side.video.empty()) {
      const std::string label = m.info.contains("model") && m.info["model"].contains("method")
                                    ? m.info["model"]["method"].get<std::string>() : "HA2G";
      render_video(path, {&m}, {label}, MelOptions{}.sample_rate, audio, d, v, opt.progress);
    } else {
      SideBySideOptions so;
      so.height = opt.height;
      so.skeleton_width = opt.width;
      so.video = v;
      so.limits = opt.audio_limits;
      so.progress = opt.progress;
      render_side_by_side(path, m, opt.side_by_side, so);
    }
  } else {
    fail("--formats", "unknown format '" + format + "' (expected json, npy, bvh, mp4)");
  }
  return path;
}

SpokenText speak_for_pipeline(const std::string& text, const SpeechOptions& o) {
  SpokenText s;
  s.speech = speak(text, o, 16000);
  s.words = known_words(s.speech.words, "tts").words;
  return s;
}

}  // namespace ha2g
