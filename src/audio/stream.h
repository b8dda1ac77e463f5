// Streaming audio input with resource limits: native-rate decoders (libsndfile here, FFmpeg in media/),
// the checked native reader, and the 16 kHz mono block reader (open → read blocks → close).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "audio/resample.h"
#include "common/error.h"

namespace ha2g {

// Limits on audio from outside files. Checked before decoding wherever the header tells (channels,
// rate, declared length) and again while decoding, because a header can lie or say nothing.
struct AudioLimits {
  double max_seconds = 4 * 3600.0;  // the most audio decoded (start + duration); default 4 h
  int max_channels = 16;
  int max_sample_rate = 1000000;
  // Finite samples larger than this are refused: above ~1e17 the float32 power spectrum overflows to
  // inf and the features become NaN. (Scale does not change the log-mel, whose reference is its max.)
  double max_abs_sample = 1e15;
  std::string duration_option = "--max-duration";  // named in the message when max_seconds is exceeded
};

// The Error thrown when audio breaks its AudioLimits (readable, but more than is accepted): a server
// answers these differently from unreadable or damaged files. too_long: the duration limit.
class AudioLimitError : public Error {
 public:
  AudioLimitError(std::string where, std::string what, bool too_long)
      : Error(std::move(where), std::move(what)), too_long_(too_long) {}
  bool too_long() const { return too_long_; }

 private:
  bool too_long_;
};

// Which part of the audio to read, as librosa.load(offset=, duration=).
struct AudioWindow {
  double start_s = 0;
  double duration_s = -1;  // < 0: to the end
};

// How librosa turned offset/duration into frames: soundfile (wav, flac, ogg) truncated `int(t·sr)`,
// audioread (everything else, through ffmpeg) rounded `int(np.round(t·sr))`.
enum class OffsetRounding { kTruncate, kRound };

// What a decoder decodes.
struct AudioStreamInfo {
  std::string source;      // the file, named in errors
  std::string backend;     // "libsndfile" | "ffmpeg"
  std::string container;   // e.g. "WAV (Microsoft)", "mov,mp4,m4a,3gp,3g2,mj2"
  std::string codec;       // e.g. "Signed 16 bit PCM", "aac"
  int sample_rate = 0, channels = 0;
  int64_t frames = -1;     // frames the header declares; -1 when it does not say
  int stream = 0;          // which of the file's audio streams (0-based)
  int n_audio_streams = 1;
  double start_offset_s = 0;  // when the first sample plays, relative to the container's start (A/V sync)
  OffsetRounding rounding = OffsetRounding::kTruncate;
  // What the reader noticed but read through (e.g. a WAV shorter than its header says: libsndfile reads
  // what is there); the commands print each as "warning: <source>: <text>".
  std::vector<std::string> warnings;
};

// A decoder of native-rate audio: interleaved float32 frames of `info().channels` samples.
class AudioDecoder {
 public:
  virtual ~AudioDecoder() = default;
  virtual const AudioStreamInfo& info() const = 0;
  // Decodes up to `max_frames` frames into `dst` (room for max_frames · channels floats); 0 at the end.
  // Error naming the file on a decode error or a file that ends before its header says.
  virtual int64_t read(float* dst, int64_t max_frames) = 0;
  // Skips `frames` frames from the current position; returns how many there were. By default decodes
  // and drops them; a decoder that can seek to the exact frame (libsndfile) does, as soundfile did.
  virtual int64_t skip(int64_t frames);
};

// libsndfile (WAV/AIFF/FLAC/OGG/... and whatever else it reads). Error naming the file when it is
// missing, a directory, not audio, or its header exceeds `limits` (checked before any decoding).
std::unique_ptr<AudioDecoder> open_sndfile(const std::string& path, const AudioLimits& limits = {});
// The same for an in-memory file image; `name` names it in errors.
std::unique_ptr<AudioDecoder> open_sndfile_bytes(std::string bytes, const std::string& name,
                                                       const AudioLimits& limits = {});
// Which files try_open_sndfile takes: all libsndfile reads, or what soundfile read when librosa
// 0.8.1 was current (libsndfile 1.0.28: no MP3, no Opus — librosa read those through audioread/ffmpeg).
enum class SndfileFormats { kAll, kSoundfile2021 };
// nullptr when libsndfile does not read the file (or it is outside `formats`); Error when the file is
// missing or a directory. No limit checks (the caller does them: check_header, NativeReader).
std::unique_ptr<AudioDecoder> try_open_sndfile(const std::string& path,
                                                     SndfileFormats formats = SndfileFormats::kAll);
// Checks a decoder's header against `limits` (channels, rate, declared length); Error naming the file.
void check_header(const AudioStreamInfo& info, const AudioLimits& limits, const AudioWindow& window = {});

// The frames of a decoder inside a window, checked: never more than limits.max_seconds decoded, every
// sample finite and within limits.max_abs_sample. Error (naming the file) on any violation, and when the
// window holds no sample.
class NativeReader {
 public:
  NativeReader(std::unique_ptr<AudioDecoder> src, const AudioLimits& limits = {}, const AudioWindow& window = {});
  const AudioStreamInfo& info() const { return src_->info(); }
  int channels() const { return src_->info().channels; }
  int sample_rate() const { return src_->info().sample_rate; }
  // Up to `max_frames` interleaved frames; 0 at the end of the window.
  int64_t read(float* dst, int64_t max_frames);
  int64_t frames_read() const { return delivered_; }
  int64_t first_frame() const { return skip_; }  // the window's first frame in the file

 private:
  void check_block(const float* x, int64_t frames) const;
  std::unique_ptr<AudioDecoder> src_;
  AudioLimits limits_;
  int64_t skip_ = 0, want_ = -1, decoded_ = 0, delivered_ = 0, cap_ = 0;
  bool skipped_ = false, ended_ = false;
};

struct AudioReadOptions {
  AudioLimits limits;
  AudioWindow window;
  Resampler resampler = Resampler::kResampy022;
  int target_rate = 16000;
};

// librosa.load(path, sr=16000, mono=True, offset=, duration=) as a stream: the window of a decoder,
// downmixed by the mean (librosa.to_mono) and resampled by StreamResampler, in blocks. Memory is a few
// blocks whatever the length. Output is bit-identical to decoding everything, downmix_mean and resample.
class AudioReader {
 public:
  AudioReader(std::unique_ptr<AudioDecoder> src, const AudioReadOptions& opt = {});
  ~AudioReader();
  const AudioStreamInfo& info() const;
  int sample_rate() const { return target_rate_; }  // the output rate (opt.target_rate)
  // Up to `max` output samples; 0 at the end.
  int64_t read(float* dst, int64_t max);
  // Everything not read yet.
  std::vector<float> read_all();
  int64_t native_frames_read() const;

 private:
  bool step(std::vector<float>& out);  // one native block through downmix and resampler; false at the end
  NativeReader native_;
  StreamResampler resampler_;
  int target_rate_;
  AudioReadOptions opt_;
  std::vector<float> block_, mono_, pending_;
  size_t pos_ = 0;
  bool done_ = false;
  std::string where_;
};

// librosa.load(path, sr=target_rate, mono=True) through libsndfile. Error naming the file.
std::vector<float> load_audio_16k(const std::string& path, Resampler r = Resampler::kResampy022,
                                  int target_rate = 16000);

}  // namespace ha2g
