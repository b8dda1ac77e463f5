// Speech detection and chunking (see segment.h).
#include "asr/segment.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace ha2g::asr {

EnergyMeter::EnergyMeter(int sr) {
  require(sr > 0, "asr", "invalid sample rate");
  hop_ = std::max<int64_t>(1, sr / 100);
}

void EnergyMeter::push(const float* x, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    sum_ += double(x[i]) * double(x[i]);
    if (++in_frame_ == hop_) {
      db_.push_back(float(10.0 * std::log10(sum_ / double(hop_) + 1e-12)));
      sum_ = 0;
      in_frame_ = 0;
    }
  }
  n_ += n;
}

EnergyTrack EnergyMeter::finish(const AsrOptions& o) {
  EnergyTrack e;
  e.hop = hop_;
  e.db = std::move(db_);
  if (in_frame_ > 0) e.db.push_back(float(10.0 * std::log10(sum_ / double(in_frame_) + 1e-12)));
  db_.clear();
  sum_ = 0;
  in_frame_ = 0;
  if (e.db.empty()) return e;
  std::vector<float> sorted = e.db;
  auto pct = [&](double p) {
    size_t k = std::min(sorted.size() - 1, size_t(p * double(sorted.size() - 1)));
    std::nth_element(sorted.begin(), sorted.begin() + ptrdiff_t(k), sorted.end());
    return sorted[k];
  };
  e.floor_db = pct(0.10);
  e.peak_db = pct(0.99);
  // Above the floor by the threshold, but never so far above it that quiet speech in a recording
  // without pauses (floor = speech level) is lost, and never below the absolute floor.
  e.threshold_db = float(std::max(o.vad_floor_dbfs, std::min(double(e.floor_db) + o.vad_threshold_db,
                                                             double(e.peak_db) - 25.0)));
  return e;
}

EnergyTrack energy_track(const float* x, int64_t n, int sr, const AsrOptions& o) {
  EnergyMeter m(sr);
  m.push(x, n);
  return m.finish(o);
}

int64_t quietest_point(const EnergyTrack& e, int64_t a, int64_t b) {
  const int64_t f0 = a / e.hop, f1 = std::max(f0 + 1, std::min<int64_t>(int64_t(e.db.size()), b / e.hop));
  int64_t best = f0;
  double best_v = 1e30;
  for (int64_t f = f0; f < f1; ++f) {
    double s = 0;
    int k = 0;
    for (int64_t g = std::max<int64_t>(0, f - 2); g <= std::min<int64_t>(int64_t(e.db.size()) - 1, f + 2); ++g, ++k)
      s += e.db[size_t(g)];
    if (k > 0 && s / k < best_v) {
      best_v = s / k;
      best = f;
    }
  }
  return std::clamp(best * e.hop + e.hop / 2, a, b - 1);
}

std::vector<Span> speech_chunks(const float* x, int64_t n, int sr, const AsrOptions& o) {
  return speech_chunks(energy_track(x, n, sr, o), n, sr, o);
}

std::vector<Span> speech_chunks(const EnergyTrack& e, int64_t n, int sr, const AsrOptions& o) {
  const int64_t frames = int64_t(e.db.size());
  const double fps = double(sr) / double(e.hop);
  std::vector<Span> runs;  // in frames
  for (int64_t f = 0; f < frames;) {
    if (e.db[size_t(f)] <= e.threshold_db) {
      ++f;
      continue;
    }
    int64_t g = f;
    while (g < frames && e.db[size_t(g)] > e.threshold_db) ++g;
    runs.push_back({f, g});
    f = g;
  }
  // Close short pauses, then drop short bursts (clicks).
  std::vector<Span> merged;
  const int64_t min_pause = int64_t(std::lround(o.min_pause_s * fps)), min_speech = int64_t(std::lround(o.min_speech_s * fps));
  for (const Span& r : runs) {
    if (!merged.empty() && r.begin - merged.back().end < min_pause) merged.back().end = r.end;
    else merged.push_back(r);
  }
  std::vector<Span> spans;
  const int64_t pad = int64_t(std::lround(o.pad_s * double(sr)));
  for (const Span& r : merged) {
    if (r.end - r.begin < std::max<int64_t>(1, min_speech)) continue;
    Span s{std::max<int64_t>(0, r.begin * e.hop - pad), std::min(n, r.end * e.hop + pad)};
    if (!spans.empty() && s.begin <= spans.back().end) spans.back().end = s.end;
    else spans.push_back(s);
  }
  // Long regions: cut at the quietest moment of the last third of each max-length piece.
  const int64_t max_len = int64_t(o.max_chunk_s * double(sr));
  std::vector<Span> out;
  for (Span s : spans) {
    while (s.end - s.begin > max_len) {
      const int64_t cut = quietest_point(e, s.begin + max_len * 2 / 3, s.begin + max_len);
      out.push_back({s.begin, cut});
      s.begin = cut;
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace ha2g::asr
