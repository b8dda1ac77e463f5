// Synthetic co-speech gesture corpus for tests and demos (NOT TED-Expressive): real espeak-ng speech from
// generated sentences, and gestures driven by that speech — beat strokes of arms, hands and fingers at
// word onsets scaled by loudness, holds in pauses, idle sway, per-speaker style — as hierarchical joint
// rotations of the TED-Expressive skeleton around its mean pose. Deterministic for a seed.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "text/words.h"

namespace ha2g::data {

// A speaker: voice + gesture style.
struct SpeakerStyle {
  std::string name;
  std::string voice = "en-us";
  int rate_wpm = 160, pitch = 50, pitch_range = 50;
  double handedness = 0.7;   // probability that a beat uses the right hand (0 = always left)
  double amplitude = 1.0;    // scale of arm strokes
  double tempo = 1.0;        // > 1: quicker, shorter strokes
  double finger_curl = 30;   // resting finger curl per segment (degrees)
  double sway = 3.0;         // idle torso sway amplitude (degrees)
};

// Style of speaker `index` (0-based) for a corpus seed: voices, rates, pitches and gesture styles spread.
SpeakerStyle speaker_style(int index, uint64_t seed);

// Gestures for speech of `duration_s` seconds with the given word timings: (n, 43, 3) float32 keypoints at
// `fps` in the TED-Expressive joint order (y down, spine at the dataset's mean spine position).
// `audio` (mono, `sample_rate`) gives each word's loudness.
torch::Tensor synth_gestures(const std::vector<float>& audio, int sample_rate, const std::vector<Word>& words,
                             double duration_s, double fps, const SpeakerStyle& style, uint64_t seed);

// A sentence of `n` words from the built-in word list.
std::string synth_sentence(uint64_t& state, int n);

struct SynthOptions {
  double minutes = 2.0;       // total speech
  int speakers = 3;
  uint64_t seed = 0;
  double clip_seconds = 10.0; // approximate clip length (each clip: sentences separated by pauses)
  double keypoint_fps = 25.0; // written keypoint rate (the builder resamples to 15 fps)
  bool progress = true;
  bool overwrite = false;
};

struct SynthReport {
  int64_t clips = 0, words = 0;
  double seconds = 0;
  std::vector<std::string> speakers;
  std::string summary() const;
};

// Writes `<clips_dir>/<speaker>_<k>.wav|.npy` and `clips.jsonl` (words inline); one video per speaker.
SynthReport synth_corpus(const std::string& clips_dir, const SynthOptions& opt);

}  // namespace ha2g::data
