// Streaming audio input (see stream.h): the libsndfile source, header and sample checks, the windowed
// native reader and the 16 kHz mono block reader.
#include "audio/stream.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>

#include "audio/wav.h"
#include "common/error.h"

namespace ha2g {
namespace {

constexpr int64_t kBlockFrames = 1 << 16;

void limit_check(bool cond, const std::string& where, const std::string& what, bool too_long) {
  if (!cond) throw AudioLimitError(where, what, too_long);
}

std::string hms(double s) {
  char buf[64];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else
    std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

struct SndCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
using SndPtr = std::unique_ptr<SNDFILE, SndCloser>;

// In-memory read-only stream for sf_open_virtual.
struct MemStream {
  std::string data;
  sf_count_t pos = 0;
};
sf_count_t mem_len(void* u) { return sf_count_t(static_cast<MemStream*>(u)->data.size()); }
sf_count_t mem_seek(sf_count_t off, int whence, void* u) {
  auto* m = static_cast<MemStream*>(u);
  const sf_count_t size = sf_count_t(m->data.size());
  sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? m->pos : size;
  sf_count_t p = base + off;
  if (p < 0 || p > size) return -1;
  m->pos = p;
  return p;
}
sf_count_t mem_read(void* dst, sf_count_t n, void* u) {
  auto* m = static_cast<MemStream*>(u);
  sf_count_t k = std::max<sf_count_t>(0, std::min(n, sf_count_t(m->data.size()) - m->pos));
  if (k > 0) std::memcpy(dst, m->data.data() + m->pos, size_t(k));
  m->pos += k;
  return k;
}
sf_count_t mem_write(const void*, sf_count_t, void*) { return 0; }
sf_count_t mem_tell(void* u) { return static_cast<MemStream*>(u)->pos; }

std::string sf_format_name(int format) {
  SF_FORMAT_INFO fi{};
  fi.format = format;
  if (sf_command(nullptr, SFC_GET_FORMAT_INFO, &fi, sizeof fi) != 0 || !fi.name) return "?";
  return fi.name;
}

// libsndfile reads a WAV whose data chunk declares more bytes than the file holds (a download or a
// recording cut short) without an error, up to the end of the file; it reports the mismatch only in its
// log, as "data : <declared> (should be <present>)". That becomes a warning: the gestures are for the part
// that is there, and the user should know the file is not what its header says.
std::optional<std::string> short_data_chunk(SNDFILE* f, int64_t frames, int rate, int format) {
  if ((format & SF_FORMAT_TYPEMASK) != SF_FORMAT_WAV || rate <= 0 || frames <= 0) return std::nullopt;
  char log[8192] = {};
  sf_command(f, SFC_GET_LOG_INFO, log, sizeof log - 1);
  const char* p = std::strstr(log, "\ndata : ");
  long long declared = 0, present = 0;
  if (!p || std::sscanf(p, "\ndata : %lld (should be %lld)", &declared, &present) != 2 || declared <= present ||
      present <= 0)
    return std::nullopt;
  // `frames` is what the present bytes hold (libsndfile's count), so the declared length scales from it.
  const double held_s = double(frames) / rate, declared_s = held_s * (double(declared) / double(present));
  char msg[200];
  std::snprintf(msg, sizeof msg, "truncated: the header declares %.2f s of audio, the file holds %.2f s; using what is there",
                declared_s, held_s);
  return std::string(msg);
}

class SndfileSource : public AudioDecoder {
 public:
  // Opens `name` (or the image in `mem`); nullptr when libsndfile does not recognise it and `soft`.
  static std::unique_ptr<SndfileSource> open(const std::string& name, std::unique_ptr<MemStream> mem, bool soft) {
    std::unique_ptr<SndfileSource> s(new SndfileSource());
    s->mem_ = std::move(mem);
    if (s->mem_) {
      SF_VIRTUAL_IO io{mem_len, mem_seek, mem_read, mem_write, mem_tell};
      s->f_.reset(sf_open_virtual(&io, SFM_READ, &s->sf_, s->mem_.get()));
    } else {
      std::error_code ec;
      require(std::filesystem::exists(name, ec), name, "no such file");
      require(!std::filesystem::is_directory(name, ec), name, "is a directory, not an audio file");
      s->f_.reset(sf_open(name.c_str(), SFM_READ, &s->sf_));
    }
    if (!s->f_) {
      if (soft) return nullptr;
      fail(name, std::string("cannot read audio: ") + sf_strerror(nullptr));
    }
    AudioStreamInfo& in = s->info_;
    in.source = name;
    in.backend = "libsndfile";
    in.container = sf_format_name(s->sf_.format & SF_FORMAT_TYPEMASK);
    in.codec = sf_format_name(s->sf_.format & SF_FORMAT_SUBMASK);
    in.sample_rate = s->sf_.samplerate;
    in.channels = s->sf_.channels;
    // libsndfile says SF_COUNT_MAX (or a value no file can hold) when the length is unknown.
    in.frames = s->sf_.frames >= 0 && s->sf_.frames < (sf_count_t(1) << 48) ? int64_t(s->sf_.frames) : -1;
    in.rounding = OffsetRounding::kTruncate;
    if (auto w = short_data_chunk(s->f_.get(), in.frames, in.sample_rate, s->sf_.format)) in.warnings.push_back(*w);
    return s;
  }
  const AudioStreamInfo& info() const override { return info_; }
  int64_t read(float* dst, int64_t max_frames) override {
    sf_count_t got = sf_readf_float(f_.get(), dst, sf_count_t(max_frames));
    if (got <= 0) {
      require(sf_error(f_.get()) == SF_ERR_NO_ERROR, info_.source, std::string("decode error: ") + sf_strerror(f_.get()));
      return 0;
    }
    return int64_t(got);
  }
  int64_t skip(int64_t frames) override {
    const sf_count_t at = sf_seek(f_.get(), 0, SEEK_CUR);
    if (at < 0 || frames <= 0) return AudioDecoder::skip(frames);
    const int64_t avail = info_.frames >= 0 ? std::max<int64_t>(0, info_.frames - at) : frames;
    const int64_t k = std::min(frames, avail);
    if (sf_seek(f_.get(), sf_count_t(k), SEEK_CUR) < 0) return AudioDecoder::skip(frames);  // not seekable: decode
    return k;
  }
  int sf_format() const { return sf_.format; }

 private:
  SndfileSource() = default;
  std::unique_ptr<MemStream> mem_;
  SF_INFO sf_{};
  SndPtr f_;
  AudioStreamInfo info_;
};

}  // namespace

int64_t AudioDecoder::skip(int64_t frames) {
  std::vector<float> scratch;
  int64_t done = 0;
  while (done < frames) {
    const int64_t n = std::min(kBlockFrames, frames - done);
    scratch.resize(size_t(n) * size_t(std::max(1, info().channels)));
    const int64_t got = read(scratch.data(), n);
    if (got == 0) break;
    done += got;
  }
  return done;
}

namespace {

int64_t frames_of(double seconds, int rate, OffsetRounding r) {
  const double x = seconds * double(rate);
  if (r == OffsetRounding::kRound) {
    double k = std::round(x);  // half away from zero; np.round rounds halves to even
    if (std::fabs(x - std::trunc(x)) == 0.5) k = 2.0 * std::round(x / 2.0);
    return int64_t(k);
  }
  return int64_t(x);
}

}  // namespace

std::unique_ptr<AudioDecoder> open_sndfile(const std::string& path, const AudioLimits& limits) {
  auto s = SndfileSource::open(path, nullptr, false);
  check_header(s->info(), limits);
  return s;
}

std::unique_ptr<AudioDecoder> open_sndfile_bytes(std::string bytes, const std::string& name,
                                                       const AudioLimits& limits) {
  auto m = std::make_unique<MemStream>();
  m->data = std::move(bytes);
  auto s = SndfileSource::open(name, std::move(m), false);
  check_header(s->info(), limits);
  return s;
}

std::unique_ptr<AudioDecoder> try_open_sndfile(const std::string& path, SndfileFormats formats) {
  auto s = SndfileSource::open(path, nullptr, true);
  if (!s) return nullptr;
  if (formats == SndfileFormats::kSoundfile2021) {
    const int major = s->sf_format() & SF_FORMAT_TYPEMASK, sub = s->sf_format() & SF_FORMAT_SUBMASK;
    if (major == SF_FORMAT_MPEG || sub == SF_FORMAT_OPUS) return nullptr;
  }
  return s;
}

void check_header(const AudioStreamInfo& in, const AudioLimits& lim, const AudioWindow& w) {
  const std::string& f = in.source;
  require(in.channels >= 1, f, "no audio channels");
  limit_check(in.channels <= lim.max_channels, f,
              std::to_string(in.channels) + " audio channels; at most " + std::to_string(lim.max_channels) +
                  " are accepted",
              false);
  limit_check(in.sample_rate >= 1 && in.sample_rate <= lim.max_sample_rate, f,
              "unsupported sample rate " + std::to_string(in.sample_rate) + " Hz", false);
  require(std::isfinite(w.start_s) && w.start_s >= 0, f, "the start time must be a number of seconds >= 0");
  require(std::isfinite(w.duration_s), f, "the duration must be a number of seconds");
  const double limit = lim.max_seconds;
  const double end = w.duration_s >= 0 ? w.start_s + w.duration_s : -1;
  limit_check(end <= limit, f,
              "the part asked for ends at " + hms(end) + ", past the " + hms(limit) + " limit (" + lim.duration_option + ")",
              true);
  if (in.frames >= 0) {
    const double declared = double(in.frames) / in.sample_rate;
    const double used = end >= 0 ? std::min(declared, end) : declared;
    limit_check(used <= limit, f,
                "is " + hms(declared) + " long, more than the " + hms(limit) + " limit (" + lim.duration_option + ")", true);
    require(w.start_s == 0 || w.start_s < declared, f,
            "the start " + hms(w.start_s) + " is past the end of the audio (" + hms(declared) + ")");
  }
}

NativeReader::NativeReader(std::unique_ptr<AudioDecoder> src, const AudioLimits& limits, const AudioWindow& window)
    : src_(std::move(src)), limits_(limits) {
  const AudioStreamInfo& in = src_->info();
  check_header(in, limits, window);
  skip_ = frames_of(window.start_s, in.sample_rate, in.rounding);
  want_ = window.duration_s >= 0 ? frames_of(window.duration_s, in.sample_rate, in.rounding) : -1;
  cap_ = int64_t(std::floor(limits.max_seconds * in.sample_rate));
}

void NativeReader::check_block(const float* x, int64_t frames) const {
  const int64_t n = frames * channels();
  float big = 0;
  bool finite = true;
  for (int64_t i = 0; i < n; ++i) {
    finite &= std::isfinite(x[i]);
    big = std::max(big, std::fabs(x[i]));
  }
  if (finite && double(big) <= limits_.max_abs_sample) return;
  for (int64_t i = 0; i < n; ++i) {
    const double t = double(skip_ + delivered_ + i / channels()) / sample_rate();
    char buf[160];
    if (!std::isfinite(x[i])) {
      std::snprintf(buf, sizeof buf, "audio contains NaN or infinite samples (at %.3f s)", t);
      fail(info().source, buf);
    }
    if (std::fabs(double(x[i])) > limits_.max_abs_sample) {
      std::snprintf(buf, sizeof buf, "sample value %g at %.3f s is out of range (|x| > %g)", double(x[i]), t,
                    limits_.max_abs_sample);
      throw AudioLimitError(info().source, buf, false);
    }
  }
}

int64_t NativeReader::read(float* dst, int64_t max_frames) {
  if (ended_ || max_frames <= 0) return 0;
  const std::string& f = info().source;
  auto decode = [&](float* to, int64_t n) {
    const int64_t got = src_->read(to, n);
    decoded_ += got;
    if (decoded_ > cap_)
      throw AudioLimitError(f, "longer than the " + hms(limits_.max_seconds) + " limit (" + limits_.duration_option +
                                   "); decoding stopped there",
                            true);
    return got;
  };
  if (!skipped_) {
    skipped_ = true;
    if (skip_ > 0) {
      limit_check(skip_ <= cap_, f,
                  "the start is past the " + hms(limits_.max_seconds) + " limit (" + limits_.duration_option + ")", true);
      const int64_t got = src_->skip(skip_);
      decoded_ += got;
      if (got < skip_)
        fail(f, "the start " + hms(double(skip_) / sample_rate()) + " is past the end of the audio (" +
                    hms(double(got) / sample_rate()) + ")");
    }
  }
  int64_t n = max_frames;
  if (want_ >= 0) n = std::min(n, want_ - delivered_);
  const int64_t got = n > 0 ? decode(dst, n) : 0;
  if (got == 0) {
    ended_ = true;
    require(delivered_ > 0, f, "no audio samples (empty or truncated file)");
    return 0;
  }
  check_block(dst, got);
  delivered_ += got;
  return got;
}

AudioReader::AudioReader(std::unique_ptr<AudioDecoder> src, const AudioReadOptions& opt)
    : native_(std::move(src), opt.limits, opt.window),
      resampler_(native_.sample_rate(), opt.target_rate, opt.resampler),
      target_rate_(opt.target_rate),
      opt_(opt),
      where_(native_.info().source) {}

AudioReader::~AudioReader() = default;

const AudioStreamInfo& AudioReader::info() const { return native_.info(); }
int64_t AudioReader::native_frames_read() const { return native_.frames_read(); }

bool AudioReader::step(std::vector<float>& out) {
  if (done_) return false;
  const int ch = native_.channels();
  block_.resize(size_t(kBlockFrames * ch));
  const int64_t got = native_.read(block_.data(), kBlockFrames);
  try {
    if (got == 0) {
      resampler_.finish(out);
      done_ = true;
      return false;
    }
    const float* mono = block_.data();
    if (ch > 1) {
      mono_.resize(size_t(got));
      downmix_mean(block_.data(), got, ch, mono_.data());
      mono = mono_.data();
    }
    resampler_.push(mono, got, out);
  } catch (const Error& e) {
    if (e.where() == where_) throw;
    fail(where_, e.detail());
  }
  return true;
}

int64_t AudioReader::read(float* dst, int64_t max) {
  int64_t n = 0;
  while (n < max) {
    if (pos_ == pending_.size()) {
      pending_.clear();
      pos_ = 0;
      while (pending_.empty() && step(pending_)) {
      }
      if (pending_.empty()) break;
    }
    const int64_t k = std::min<int64_t>(max - n, int64_t(pending_.size() - pos_));
    std::memcpy(dst + n, pending_.data() + pos_, size_t(k) * sizeof(float));
    pos_ += size_t(k);
    n += k;
  }
  return n;
}

std::vector<float> AudioReader::read_all() {
  std::vector<float> out(pending_.begin() + long(pos_), pending_.end());
  pending_.clear();
  pos_ = 0;
  const AudioStreamInfo& in = native_.info();
  if (in.frames > 0) {  // a hint only (the header may lie): never more than the limit allows
    double secs = std::min(double(in.frames) / in.sample_rate, opt_.limits.max_seconds);
    if (opt_.window.duration_s >= 0) secs = std::min(secs, opt_.window.duration_s);
    out.reserve(size_t(secs * target_rate_) + 16);
  }
  while (step(out)) {
  }
  return out;
}

std::vector<float> load_audio_16k(const std::string& path, Resampler r, int target_rate) {
  AudioReadOptions o;
  o.resampler = r;
  o.target_rate = target_rate;
  AudioReader reader(open_sndfile(path, o.limits), o);
  return reader.read_all();
}

}  // namespace ha2g
