// libsndfile-backed audio decoding (files and in-memory images), librosa-style downmix, atomic WAV output.
#include "audio/wav.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

struct SndCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
using SndPtr = std::unique_ptr<SNDFILE, SndCloser>;

// In-memory read-only stream for sf_open_virtual.
struct MemStream {
  const char* data;
  sf_count_t size, pos;
};
sf_count_t mem_len(void* u) { return static_cast<MemStream*>(u)->size; }
sf_count_t mem_seek(sf_count_t off, int whence, void* u) {
  auto* m = static_cast<MemStream*>(u);
  sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? m->pos : m->size;
  sf_count_t p = base + off;
  if (p < 0 || p > m->size) return -1;
  m->pos = p;
  return p;
}
sf_count_t mem_read(void* dst, sf_count_t n, void* u) {
  auto* m = static_cast<MemStream*>(u);
  sf_count_t k = std::max<sf_count_t>(0, std::min(n, m->size - m->pos));
  if (k > 0) std::memcpy(dst, m->data + m->pos, size_t(k));
  m->pos += k;
  return k;
}
sf_count_t mem_write(const void*, sf_count_t, void*) { return 0; }
sf_count_t mem_tell(void* u) { return static_cast<MemStream*>(u)->pos; }

// Reads every frame of an opened file, validating what the header claims against what is really there.
Audio read_all(SNDFILE* f, const SF_INFO& info, const std::string& where, int64_t max_frames) {
  require(info.channels >= 1 && info.channels <= 64, where,
          "unsupported channel count " + std::to_string(info.channels));
  require(info.samplerate >= 1 && info.samplerate <= 1000000, where,
          "unsupported sample rate " + std::to_string(info.samplerate));
  require(info.frames >= 0, where, "invalid frame count");
  require(info.frames <= max_frames, where,
          "too long: " + std::to_string(info.frames) + " frames (limit " + std::to_string(max_frames) + ")");
  Audio a;
  a.sample_rate = info.samplerate;
  a.channels = info.channels;
  // Read in blocks instead of trusting the header's frame count for one big allocation: a truncated
  // file claims more frames than it has.
  const sf_count_t block = 1 << 16;
  std::vector<float> buf(size_t(block) * size_t(info.channels));
  while (true) {
    sf_count_t got = sf_readf_float(f, buf.data(), block);
    if (got <= 0) break;
    a.samples.insert(a.samples.end(), buf.begin(), buf.begin() + got * info.channels);
    require(int64_t(a.samples.size()) / info.channels <= max_frames, where, "too long");
  }
  require(sf_error(f) == SF_ERR_NO_ERROR, where, std::string("decode error: ") + sf_strerror(f));
  require(!a.samples.empty(), where, "no audio samples (empty or truncated file)");
  for (float v : a.samples)
    if (!std::isfinite(v)) fail(where, "audio contains NaN or infinite samples");
  return a;
}

}  // namespace

Audio load_audio(const std::string& path, int64_t max_frames) {
  std::error_code ec;
  require(std::filesystem::exists(path, ec), path, "no such file");
  require(!std::filesystem::is_directory(path, ec), path, "is a directory, not an audio file");
  SF_INFO info{};
  SndPtr f(sf_open(path.c_str(), SFM_READ, &info));
  if (!f) fail(path, std::string("cannot read audio: ") + sf_strerror(nullptr));
  return read_all(f.get(), info, path, max_frames);
}

AudioInfo probe_audio(const std::string& path) {
  std::error_code ec;
  require(std::filesystem::is_regular_file(path, ec), path, "no such file");
  SF_INFO info{};
  SndPtr f(sf_open(path.c_str(), SFM_READ, &info));
  if (!f) fail(path, std::string("cannot read audio: ") + sf_strerror(nullptr));
  return {info.samplerate, info.channels, int64_t(info.frames)};
}

Audio decode_audio(const std::string& bytes, const std::string& source, int64_t max_frames) {
  MemStream m{bytes.data(), sf_count_t(bytes.size()), 0};
  SF_VIRTUAL_IO io{mem_len, mem_seek, mem_read, mem_write, mem_tell};
  SF_INFO info{};
  SndPtr f(sf_open_virtual(&io, SFM_READ, &info, &m));
  if (!f) fail(source, std::string("cannot read audio: ") + sf_strerror(nullptr));
  return read_all(f.get(), info, source, max_frames);
}

std::vector<float> downmix_mean(const Audio& a) {
  require(a.channels >= 1, "downmix", "audio has no channels");
  const int64_t n = a.frames();
  const int c = a.channels;
  if (c == 1) return a.samples;
  std::vector<float> out(static_cast<size_t>(n));
  const float fc = float(c);
  for (int64_t i = 0; i < n; ++i) {
    const float* s = a.samples.data() + i * c;
    float acc = 0.0f;  // numpy reduces along the channel axis row by row, starting from 0
    for (int ch = 0; ch < c; ++ch) acc += s[ch];
    out[size_t(i)] = acc / fc;
  }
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
