// Whole-file audio decoding (libsndfile through the checked NativeReader), librosa-style downmix, atomic WAV output.
#include "audio/wav.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

struct SndCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
using SndPtr = std::unique_ptr<SNDFILE, SndCloser>;

// Every frame of a checked reader, in memory.
Audio read_all(NativeReader& r, int64_t max_samples) {
  Audio a;
  a.sample_rate = r.sample_rate();
  a.channels = r.channels();
  const int64_t block = 1 << 16;
  std::vector<float> buf(size_t(block) * size_t(a.channels));
  while (int64_t got = r.read(buf.data(), block)) {
    require(int64_t(a.samples.size()) + got * a.channels <= max_samples, r.info().source,
            "too large to hold in memory: more than " + std::to_string(max_samples) + " samples");
    a.samples.insert(a.samples.end(), buf.begin(), buf.begin() + got * a.channels);
  }
  return a;
}

}  // namespace

Audio load_audio(const std::string& path, const AudioLimits& limits, int64_t max_samples) {
  NativeReader r(open_sndfile(path, limits), limits);
  return read_all(r, max_samples);
}

Audio decode_audio(const std::string& bytes, const std::string& source, const AudioLimits& limits,
                   int64_t max_samples) {
  NativeReader r(open_sndfile_bytes(bytes, source, limits), limits);
  return read_all(r, max_samples);
}

void downmix_mean(const float* interleaved, int64_t n, int c, float* out) {
  const float fc = float(c);
  for (int64_t i = 0; i < n; ++i) {
    const float* s = interleaved + i * c;
    float acc = 0.0f;  // numpy reduces along the channel axis row by row, starting from 0
    for (int ch = 0; ch < c; ++ch) acc += s[ch];
    out[i] = acc / fc;
  }
}

std::vector<float> downmix_mean(const Audio& a) {
  require(a.channels >= 1, "downmix", "audio has no channels");
  if (a.channels == 1) return a.samples;
  std::vector<float> out(static_cast<size_t>(a.frames()));
  downmix_mean(a.samples.data(), a.frames(), a.channels, out.data());
  return out;
}

void write_wav(const std::string& path, const float* samples, int64_t frames, int sample_rate, int channels,
               WavEncoding encoding) {
  require(sample_rate > 0 && channels > 0, path, "invalid sample rate or channel count");
  require(frames >= 0, path, "negative frame count");
  SF_INFO info{};
  info.samplerate = sample_rate;
  info.channels = channels;
  info.format = SF_FORMAT_WAV | (encoding == WavEncoding::kPcm16 ? SF_FORMAT_PCM_16 : SF_FORMAT_FLOAT);
  const std::string tmp = temp_path_for(path);
  {
    SndPtr f(sf_open(tmp.c_str(), SFM_WRITE, &info));
    if (!f) fail(path, std::string("cannot write: ") + sf_strerror(nullptr));
    sf_command(f.get(), SFC_SET_CLIPPING, nullptr, SF_TRUE);
    sf_count_t done = frames > 0 ? sf_writef_float(f.get(), samples, frames) : 0;
    if (done != frames) {
      std::string err = sf_strerror(f.get());
      f.reset();
      std::remove(tmp.c_str());
      fail(path, "write failed: " + err);
    }
    sf_write_sync(f.get());
  }
  rename_atomic(tmp, path);
}

}  // namespace ha2g
