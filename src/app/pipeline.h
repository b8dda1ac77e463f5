// The `generate` / `say` pipeline shared by the CLI, the benchmark and the end-to-end tests: model
// loading with the default path, speaker and seed-pose resolution, generation, and writing the outputs
// (gestures.json / .npy / .bvh / .mp4) into a folder.
#pragma once
#include <string>
#include <vector>

#include "infer/generate.h"
#include "media/audio_input.h"
#include "modelfile/model_file.h"
#include "render/motion.h"
#include "render/side_by_side.h"
#include "render/video.h"
#include "text/tts.h"

namespace ha2g {

struct PipelineOptions {
  std::string model_path;          // empty = default_model_path()
  std::string device = "cpu";
  std::string speaker = "random";  // integer id, a speaker name from the model's vocabulary, or "random"
  std::string seed_poses_path;     // gestures.json / .npy (keypoints or normalized); its LAST n_pre frames seed
  uint64_t seed = 0;
  std::vector<std::string> quirk_overrides;  // "name=true|false" → quirks.<name>
  bool trim_to_audio = true;
  std::string out_dir = "out";
  std::vector<std::string> formats = {"json", "npy", "bvh", "mp4"};
  BoneLengths bone_lengths = BoneLengths::published;
  int width = 640, height = 480;
  std::string codec = "auto";
  SideBySideSource side_by_side;   // video set: gestures.mp4 shows it on the left (--render side-by-side)
  AudioLimits audio_limits;        // for re-reading the source's audio into that MP4
  bool progress = true;
  nlohmann::json words_info;       // where the words came from (app/words.h ResolvedWords::info()): settings.words
  std::string bvh_skeleton;        // gestures.bvh retargeted onto this character's BVH hierarchy ("" = ha2g's skeleton)
  std::string bvh_map;             // its joint map: preset or YAML file ("" = detected)
  // Keep the whole output in PipelineReport::result.normalized. Off, the frames go only into the files
  // (written as they are generated) and on_frames, so memory does not grow with the input's length.
  bool keep_result = false;
};

// "json,npy" → {"json", "npy"}; Error on an unknown format or an empty list.
std::vector<std::string> parse_formats(const std::string& list);

struct PipelineReport {
  GenerateResult result;             // .normalized only with PipelineOptions::keep_result
  std::vector<std::string> written;  // paths, in order
  double total_seconds = 0;
  std::string summary;               // "12.0 s of speech → 180 frames in 0.9 s (13.3× real time)"
  std::vector<std::string> warnings; // also printed on stderr
};

// Loads the model, generates from 16 kHz mono samples (with optional words), writes the outputs (json, npy
// and bvh as the frames are generated: MotionFileStream).
// `audio_info` is stored in gestures.json ("audio" block). Checks the output folder is writable before
// any work. Error (one line) on any problem.
PipelineReport run_pipeline(const std::vector<float>& samples_16k, const std::vector<Word>& words,
                            const nlohmann::json& audio_info, const PipelineOptions& opt);

// A model loaded once and reused for many runs (the server shares one between its workers: generation
// only reads it). `path` empty = default_model_path().
// The file may hold HA2G or any baseline (model_file_kind); both generate with the same chunking and outputs.
struct PipelineModel {
  std::string path;
  std::string device = "cpu";
  LoadedModel loaded;       // HA2G, eval mode, on `device` (model undefined when the file holds a baseline)
  LoadedBaseline baseline;  // a baseline, eval mode, on `device` (model undefined for HA2G)
  bool is_baseline() const { return bool(baseline.model); }
  const ModelConfig& config() const { return is_baseline() ? baseline.config : loaded.config; }
  const ModelFileInfo& info() const { return is_baseline() ? baseline.info : loaded.info; }
  int64_t n_parameters() const;
};
PipelineModel load_pipeline_model(const std::string& path, const std::string& device = "cpu");

// run_pipeline with a loaded model (opt.model_path and opt.device are not used). `on_frames` (optional)
// receives the final frames of each 2-s chunk as soon as it is generated (see FrameBlock); it may throw to
// abandon the run, which then writes nothing. Safe to call from several threads with the same model.
PipelineReport run_pipeline(const PipelineModel& model, const std::vector<float>& samples_16k,
                            const std::vector<Word>& words, const nlohmann::json& audio_info,
                            const PipelineOptions& opt, const FrameCallback& on_frames = {});

// run_pipeline on speech in a file, streamed: for HA2G models the log-mel is computed while the file is
// decoded (generate_from_stream) and gestures.mp4 decodes the file again for its soundtrack, so memory
// does not grow with the length of the input (no 16 kHz signal is held: 230 MB per hour). Baselines (some
// read the waveform) read the samples whole. gestures.json's "audio" block is media::audio_input_json of
// what was decoded, with `audio_info`'s fields added; the reader's warnings are printed as by
// media::load_audio_input.
PipelineReport run_pipeline_streamed(const media::AudioInput& input, const std::vector<Word>& words,
                                     const nlohmann::json& audio_info, const PipelineOptions& opt);

// Writes <out_dir>/gestures.<format> (json | npy | bvh | mp4; the video muxes `samples_16k`, 16 kHz mono,
// with opt's size, codec and progress) and returns its path. What run_pipeline writes per format; the
// server also uses it to make a download on demand.
std::string write_pipeline_output(const std::string& format, const std::string& out_dir, const Motion& m,
                                  const std::vector<float>& samples_16k, const PipelineOptions& opt);
// The same with the video's soundtrack from `audio` (16 kHz mono samples, read once; e.g. a reader on the
// source file); `audio` is not used for the other formats.
std::string write_pipeline_output(const std::string& format, const std::string& out_dir, const Motion& m,
                                  const AudioSource& audio, const PipelineOptions& opt);

// The input of `say`: `text` spoken by espeak-ng at 16 kHz, and its words normalised as the training
// transcripts were (normalize_word; words that normalise to nothing are dropped).
struct SpokenText {
  Speech speech;
  std::vector<Word> words;
};
SpokenText speak_for_pipeline(const std::string& text, const SpeechOptions& o);

}  // namespace ha2g
