// Energy-based speech detection on 16 kHz mono audio: the stretches worth decoding, cut into chunks of
// bounded length at the quietest moments.
#pragma once
#include <cstdint>
#include <vector>

#include "asr/options.h"

namespace ha2g::asr {

struct Span {
  int64_t begin = 0, end = 0;  // samples, [begin, end)
  double seconds(int sr) const { return double(end - begin) / sr; }
};

// Per-frame energy of 10 ms frames in dB full scale (a full-scale square wave is 0 dB).
struct EnergyTrack {
  int64_t hop = 160;           // samples per frame
  std::vector<float> db;       // one value per frame
  float floor_db = -120, peak_db = -120, threshold_db = 0;  // noise floor (10th percentile), 99th percentile, speech threshold
};
EnergyTrack energy_track(const float* x, int64_t n, int sample_rate, const AsrOptions& o);

// energy_track of samples that arrive in blocks (a stream): the same values for any split.
class EnergyMeter {
 public:
  explicit EnergyMeter(int sample_rate);
  void push(const float* x, int64_t n);
  int64_t n_samples() const { return n_; }
  EnergyTrack finish(const AsrOptions& o);  // the track of everything pushed, with its thresholds

 private:
  int64_t hop_ = 160, n_ = 0, in_frame_ = 0;
  double sum_ = 0;
  std::vector<float> db_;
};

// Speech regions (padded, merged), each at most o.max_chunk_s long; increasing and disjoint. Empty for silence.
std::vector<Span> speech_chunks(const float* x, int64_t n, int sample_rate, const AsrOptions& o);
// The same from the energy track of the n samples.
std::vector<Span> speech_chunks(const EnergyTrack& e, int64_t n, int sample_rate, const AsrOptions& o);

// The sample at the centre of the quietest 50 ms within [a, b) (a < b ≤ n), for cutting speech.
int64_t quietest_point(const EnergyTrack& e, int64_t a, int64_t b);

}  // namespace ha2g::asr
