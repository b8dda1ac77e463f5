// Synthetic speech + gesture corpus (see synth.h): espeak-ng speech, speech-driven joint rotations.
#include "data/synth.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <random>

#include "audio/wav.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"
#include "data/build.h"
#include "io/npy.h"
#include "skeleton/skeleton.h"
#include "text/tts.h"

namespace ha2g::data {
namespace fs = std::filesystem;

namespace {

using Mat = std::array<double, 9>;
using Vec = std::array<double, 3>;
constexpr double kDeg = M_PI / 180.0;

Mat identity() { return {1, 0, 0, 0, 1, 0, 0, 0, 1}; }

Mat mul(const Mat& a, const Mat& b) {
  Mat c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c[size_t(3 * i + j)] = a[size_t(3 * i)] * b[size_t(j)] + a[size_t(3 * i + 1)] * b[size_t(3 + j)] + a[size_t(3 * i + 2)] * b[size_t(6 + j)];
  return c;
}

Vec rotate_vec(const Mat& m, const Vec& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

// Rotation by `angle` (radians) about the unit `axis` (Rodrigues).
Mat rot(const Vec& axis, double angle) {
  const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  return {t * x * x + c,     t * x * y - s * z, t * x * z + s * y, t * x * y + s * z, t * y * y + c,
          t * y * z - s * x, t * x * z - s * y, t * y * z + s * x, t * z * z + c};
}
const Vec kX{1, 0, 0}, kY{0, 1, 0}, kZ{0, 0, 1};

// A smooth stroke: raised cosine on [0, 1].
double bump(double u) { return (u <= 0 || u >= 1) ? 0.0 : 0.5 * (1 - std::cos(2 * M_PI * u)); }

uint64_t splitmix(uint64_t& s) {
  uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double uniform(uint64_t& s) { return double(splitmix(s) >> 11) * (1.0 / 9007199254740992.0); }

const char* const kWords[] = {
    "the", "people", "world", "think", "really", "know", "because", "time", "today", "going", "first", "great",
    "little", "different", "important", "story", "years", "thing", "actually", "never", "always", "idea",
    "start", "change", "together", "something", "every", "question", "answer", "children", "water", "city",
    "music", "light", "future", "science", "learn", "problem", "simple", "beautiful", "moment", "believe",
    "country", "small", "maybe", "right", "should", "could", "would", "about", "after", "before", "again",
    "family", "money", "power", "happy", "friends", "design", "human", "brain", "energy", "planet", "ocean",
    "teacher", "school", "language", "machine", "picture", "number", "history", "hundred", "thousand",
    "million", "percent", "imagine", "remember", "discover", "build", "create", "share", "listen", "speak",
    "walk", "open", "close", "here", "there", "where", "what", "when", "which", "who", "why", "how", "and",
    "but", "so", "we", "you", "they", "this", "that", "is", "was", "can", "will", "have", "make", "see", "look",
    "find", "give", "take", "tell", "work", "life", "day", "way", "new", "old", "big", "good", "long", "last",
};
constexpr int kNumWords = int(sizeof(kWords) / sizeof(kWords[0]));

// Voice names as espeak_SetVoiceByName accepts them (identifiers and "+variant"s, not "en-gb").
const char* const kVoices[] = {"en-us", "en+f3", "en-gb-scotland", "en-us+f2", "en-gb-x-rp", "en-029", "en", "en-gb-x-gbclan"};

// Smoothed random walk: a slowly varying value in about [−1, 1].
struct Wander {
  double x = 0, v = 0;
  double step(uint64_t& s, double dt) {
    v += (uniform(s) * 2 - 1) * 3.0 * dt - v * 1.5 * dt - x * 0.8 * dt;
    x += v * dt * 2.0;
    return x;
  }
};

struct Chains {
  int spine = -1, neck_nose = -1;
  int upper[2] = {-1, -1}, fore[2] = {-1, -1};
  std::vector<std::vector<int>> fingers[2];  // per side, per finger: 3 bones from the wrist outwards
};

Chains find_chains(const Skeleton& sk) {
  Chains c;
  auto bone = [&](int p, int ch) {
    for (int j = 0; j < sk.n_bones(); ++j)
      if (sk.bones[size_t(j)].parent == p && sk.bones[size_t(j)].child == ch) return j;
    fail("synth", "skeleton lacks bone " + std::to_string(p) + "→" + std::to_string(ch));
  };
  c.spine = bone(0, 1);
  c.neck_nose = bone(1, 38);
  const int sh[2] = {2, 3}, el[2] = {4, 5}, wr[2] = {6, 7};
  for (int s = 0; s < 2; ++s) {
    c.upper[s] = bone(sh[s], el[s]);
    c.fore[s] = bone(el[s], wr[s]);
    for (int j = 0; j < sk.n_bones(); ++j) {
      if (sk.bones[size_t(j)].parent != wr[s]) continue;
      std::vector<int> chain{j};
      for (int k = 0; k < 2; ++k) {
        int next = -1;
        for (int m = 0; m < sk.n_bones(); ++m)
          if (sk.bones[size_t(m)].parent == sk.bones[size_t(chain.back())].child) next = m;
        if (next < 0) break;
        chain.push_back(next);
      }
      c.fingers[s].push_back(chain);
    }
  }
  return c;
}

}  // namespace

std::string SynthReport::summary() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%lld clips, %.1f s of speech, %lld words, %zu speakers", (long long)clips, seconds,
                (long long)words, speakers.size());
  return buf;
}

SpeakerStyle speaker_style(int index, uint64_t seed) {
  uint64_t s = seed * 1000003ull + uint64_t(index) * 7919ull + 17;
  SpeakerStyle st;
  st.name = "spk" + std::to_string(index);
  st.voice = kVoices[index % int(sizeof(kVoices) / sizeof(kVoices[0]))];
  st.rate_wpm = 135 + int(uniform(s) * 60);
  st.pitch = 25 + int(uniform(s) * 50);
  st.pitch_range = 30 + int(uniform(s) * 50);
  st.handedness = index % 3 == 2 ? 0.25 + 0.15 * uniform(s) : 0.65 + 0.3 * uniform(s);
  st.amplitude = 0.75 + 0.6 * uniform(s);
  st.tempo = 0.8 + 0.5 * uniform(s);
  st.finger_curl = 18 + 25 * uniform(s);
  st.sway = 1.5 + 2.5 * uniform(s);
  return st;
}

std::string synth_sentence(uint64_t& state, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) {
    if (i) out += ' ';
    out += kWords[splitmix(state) % uint64_t(kNumWords)];
  }
  return out;
}

torch::Tensor synth_gestures(const std::vector<float>& audio, int sample_rate, const std::vector<Word>& words,
                             double duration_s, double fps, const SpeakerStyle& st, uint64_t seed) {
  const Skeleton& sk = ted_expressive();
  require(duration_s > 0 && fps > 0, "synth", "bad duration or fps");
  const int64_t n = std::max<int64_t>(1, int64_t(std::floor(duration_s * fps)));
  const int B = sk.n_bones();
  const Chains ch = find_chains(sk);
  uint64_t rs = seed ^ 0xA5A5A5A5ull;

  // Rest directions: the mean direction vectors, made unit length.
  std::vector<Vec> d0(static_cast<size_t>(B));
  for (int j = 0; j < B; ++j) {
    Vec v{sk.mean_dir_vec[size_t(3 * j)], sk.mean_dir_vec[size_t(3 * j + 1)], sk.mean_dir_vec[size_t(3 * j + 2)]};
    double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    d0[size_t(j)] = {v[0] / l, v[1] / l, v[2] / l};
  }
  std::vector<int> parent_bone(size_t(B), -1);
  for (int j = 0; j < B; ++j)
    for (int m = 0; m < B; ++m)
      if (sk.bones[size_t(m)].child == sk.bones[size_t(j)].parent) parent_bone[size_t(j)] = m;

  // Per-word loudness (RMS, relative to the loudest word) and beat hand.
  struct Beat {
    double onset, end, loud, dur;
    int hand;  // 0 left, 1 right, 2 both
  };
  std::vector<Beat> beats;
  double max_rms = 1e-9;
  std::vector<double> rms;
  for (const auto& w : words) {
    int64_t a = std::clamp<int64_t>(int64_t(w.start * sample_rate), 0, int64_t(audio.size()));
    int64_t b = std::clamp<int64_t>(int64_t(w.end * sample_rate), a, int64_t(audio.size()));
    double s = 0;
    for (int64_t i = a; i < b; ++i) s += double(audio[size_t(i)]) * audio[size_t(i)];
    rms.push_back(b > a ? std::sqrt(s / double(b - a)) : 0.0);
    max_rms = std::max(max_rms, rms.back());
  }
  for (size_t i = 0; i < words.size(); ++i) {
    double u = uniform(rs);
    int hand = u < 0.18 ? 2 : (uniform(rs) < st.handedness ? 1 : 0);
    beats.push_back({words[i].start, words[i].end, 0.35 + 0.65 * rms[i] / max_rms, (0.3 + 0.15 * uniform(rs)) / st.tempo,
                     hand});
  }
  const double phase[4] = {uniform(rs) * 6.28, uniform(rs) * 6.28, uniform(rs) * 6.28, uniform(rs) * 6.28};
  Wander wander[8];
  const int dominant = st.handedness >= 0.5 ? 1 : 0;

  auto out = torch::empty({n, sk.n_joints, 3}, torch::kFloat32);
  float* P = out.data_ptr<float>();
  const double dt = 1.0 / fps;
  double envelope = 0.2, hold_until = -1;
  size_t next_word = 0;
  for (int64_t f = 0; f < n; ++f) {
    const double t = double(f) * dt;
    // Speaking envelope with holds: 1 while talking and for a while after, then the arms relax.
    bool talking = false;
    while (next_word < words.size() && words[next_word].end + 0.35 < t) ++next_word;
    for (size_t i = next_word; i < words.size() && words[i].start - 0.2 <= t; ++i)
      if (t <= words[i].end + 0.35) talking = true;
    if (talking) hold_until = t + 0.6 + 0.4 / st.tempo;
    const double target = (talking || t < hold_until) ? 1.0 : 0.25;
    envelope += (target - envelope) * (1 - std::exp(-dt / 0.35));

    double stroke[2] = {0, 0}, nod = 0;
    for (const auto& b : beats) {
      const double u = (t - (b.onset - 0.1)) / b.dur;
      if (u <= 0 || u >= 1) continue;
      const double v = b.loud * bump(u);
      if (b.hand == 0 || b.hand == 2) stroke[0] += v;
      if (b.hand == 1 || b.hand == 2) stroke[1] += v;
      nod += v;
    }
    for (double& s : stroke) s = std::min(s, 1.3);
    nod = std::min(nod, 1.3);
    double wn[8];
    for (int k = 0; k < 8; ++k) wn[k] = wander[k].step(rs, dt);

    std::vector<Mat> local(size_t(B), identity());
    local[size_t(ch.spine)] = mul(rot(kZ, (st.sway * std::sin(2 * M_PI * 0.21 * t + phase[0]) +
                                           0.5 * st.sway * std::sin(2 * M_PI * 0.13 * t + phase[1])) * kDeg),
                                  rot(kX, (0.6 * st.sway * std::sin(2 * M_PI * 0.17 * t + phase[2]) + 1.5 * envelope +
                                           wn[0]) * kDeg));
    local[size_t(ch.neck_nose)] = rot(kX, (4.0 * nod + 2.0 * std::sin(2 * M_PI * 0.11 * t + phase[3]) + 2 * wn[1]) * kDeg);
    for (int s = 0; s < 2; ++s) {
      const double raise = envelope * (s == dominant ? 1.0 : 0.55);
      const double a = st.amplitude;
      const double fwd = a * (12 * raise + 18 * stroke[s]) + 3 * wn[2 + s];
      const double abd = a * (6 * raise + 8 * stroke[s]) + 2 * wn[4 + s];
      const double flex = a * (20 * raise + 22 * stroke[s]) + 4 * wn[6 + (s ^ 1)];
      // Forward raise turns the hanging arm towards −z (forward); abduction away from the body (±x).
      local[size_t(ch.upper[s])] = mul(rot(kZ, (s == 0 ? -abd : abd) * kDeg), rot(kX, -fwd * kDeg));
      local[size_t(ch.fore[s])] = rot(kX, -flex * kDeg);
      const double curl = st.finger_curl * (1 - 0.55 * std::min(1.0, stroke[s]));
      const double wrist = 12 * stroke[s] * a - 5;
      for (size_t fi = 0; fi < ch.fingers[s].size(); ++fi) {
        const bool thumb = fi + 1 == ch.fingers[s].size();
        const double scale[3] = {1.0, 1.15, 0.8};
        for (size_t k = 0; k < ch.fingers[s][fi].size(); ++k) {
          const double c = curl * scale[k] * (thumb ? 0.4 : 1.0) * (1 + 0.1 * double(fi) - 0.2);
          Mat m = rot(thumb ? kZ : kX, (s == 0 && thumb ? -c : c) * kDeg);
          if (k == 0) m = mul(rot(kX, -wrist * kDeg), m);  // wrist flexion moves every finger
          local[size_t(ch.fingers[s][fi][k])] = m;
        }
      }
    }
    // Forward kinematics: bones are in topological order (parents first).
    std::vector<Mat> world(static_cast<size_t>(B));
    std::vector<Vec> joint(size_t(sk.n_joints), Vec{0, 0, 0});
    for (int j = 0; j < B; ++j) {
      const int pb = parent_bone[size_t(j)];
      world[size_t(j)] = pb < 0 ? local[size_t(j)] : mul(world[size_t(pb)], local[size_t(j)]);
      const Vec d = rotate_vec(world[size_t(j)], d0[size_t(j)]);
      const auto& bn = sk.bones[size_t(j)];
      for (int k = 0; k < 3; ++k) joint[size_t(bn.child)][size_t(k)] = joint[size_t(bn.parent)][size_t(k)] + bn.length * d[size_t(k)];
    }
    // Place the spine where the dataset's mean pose has it, with a little weight shift.
    const Vec root{sk.mean_pose[0] + 0.01 * std::sin(2 * M_PI * 0.09 * t + phase[1]), sk.mean_pose[1],
                   sk.mean_pose[2] + 0.005 * wn[3]};
    for (int jn = 0; jn < sk.n_joints; ++jn)
      for (int k = 0; k < 3; ++k) P[(f * sk.n_joints + jn) * 3 + k] = float(joint[size_t(jn)][size_t(k)] + root[size_t(k)]);
  }
  return out;
}

SynthReport synth_corpus(const std::string& dir, const SynthOptions& opt) {
  require(opt.minutes > 0 && opt.minutes <= 600, "--minutes", "must be in (0, 600]");
  require(opt.speakers >= 1 && opt.speakers <= 64, "--speakers", "must be in 1..64");
  require(opt.clip_seconds >= 4 && opt.clip_seconds <= 120, "--clip-seconds", "must be in [4, 120]");
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    require(opt.overwrite, dir, "output folder is not empty (use --overwrite)");
    require(fs::exists(fs::path(dir) / "clips.jsonl"), dir, "refusing to overwrite a folder that is not a synthetic corpus");
    remove_tree(dir);  // never follows a symlink planted inside
  }
  ensure_dir(dir);
  constexpr int kRate = 16000;
  std::vector<SpeakerStyle> styles;
  SynthReport rep;
  for (int s = 0; s < opt.speakers; ++s) {
    styles.push_back(speaker_style(s, opt.seed));
    rep.speakers.push_back(styles.back().name);
  }
  const double total = opt.minutes * 60.0;
  uint64_t rs = opt.seed * 0x9E3779B97F4A7C15ull + 1;
  std::vector<ClipSpec> clips;
  std::vector<int> per_speaker(size_t(opt.speakers), 0);
  Progress prog("synthesize", int64_t(std::ceil(total)), opt.progress);
  int turn = 0;
  while (rep.seconds < total - 1e-6) {
    const int s = turn++ % opt.speakers;
    const auto& st = styles[size_t(s)];
    const double want = std::min(total - rep.seconds, opt.clip_seconds * (0.8 + 0.4 * uniform(rs)));
    const double target = std::max(want, 4.0);
    std::vector<float> audio(size_t(0.3 * kRate), 0.f);
    std::vector<Word> words;
    SpeechOptions so;
    so.voice = st.voice;
    so.rate_wpm = st.rate_wpm;
    so.pitch = st.pitch;
    so.pitch_range = st.pitch_range;
    while (double(audio.size()) / kRate < target) {
      const std::string text = synth_sentence(rs, 4 + int(uniform(rs) * 8));
      Speech sp = speak(text, so, kRate);
      const double off = double(audio.size()) / kRate;
      for (auto w : sp.words) {
        w.start += off;
        w.end += off;
        words.push_back(w);
      }
      audio.insert(audio.end(), sp.samples.begin(), sp.samples.end());
      audio.insert(audio.end(), size_t((0.25 + 0.7 * uniform(rs)) * kRate), 0.f);
    }
    const double dur = double(audio.size()) / kRate;
    const uint64_t gseed = splitmix(rs);
    auto kp = synth_gestures(audio, kRate, words, dur, opt.keypoint_fps, st, gseed);
    char name[64];
    std::snprintf(name, sizeof name, "%s_%03d", st.name.c_str(), per_speaker[size_t(s)]++);
    ClipSpec c;
    c.name = name;
    c.audio = c.name + ".wav";
    c.keypoints = c.name + ".npy";
    c.fps = opt.keypoint_fps;
    c.video = st.name;
    c.speaker = st.name;
    c.inline_words = true;
    for (const auto& w : words) c.words.push_back({w.word, w.start, w.end});
    write_wav((fs::path(dir) / c.audio).string(), audio, kRate);
    save_npy((fs::path(dir) / c.keypoints).string(), kp);
    clips.push_back(std::move(c));
    rep.clips++;
    rep.words += int64_t(words.size());
    rep.seconds += dur;
    prog.step(int64_t(dur));
  }
  prog.finish();
  write_manifest(dir, clips);
  return rep;
}

}  // namespace ha2g::data
