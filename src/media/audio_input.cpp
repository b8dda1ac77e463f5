// FFmpeg audio decoding as an AudioDecoder, the libsndfile/FFmpeg choice, and speech input (audio_input.h).
#include "media/audio_input.h"

#include <cstdio>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libswresample/swresample.h>
}

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/error.h"
#include "media/container.h"

namespace ha2g::media {
namespace {

// A decoded frame larger than this is not audio from a real encoder.
constexpr int kMaxFrameSamples = 1 << 20;

// The stream the ffmpeg command line maps by default (and so the one librosa got through audioread):
// the default-marked one first, then the most channels, then the first.
int pick_audio_stream(const Container& c) {
  int best = -1;
  int64_t best_score = -1;
  for (int idx : c.audio_streams()) {
    const StreamSummary& s = c.streams()[size_t(idx)];
    const int64_t score = int64_t(s.is_default) * 5000000 + s.channels;
    if (score > best_score) {
      best_score = score;
      best = idx;
    }
  }
  return best;
}

class FfmpegAudioDecoder : public AudioDecoder {
 public:
  FfmpegAudioDecoder(std::unique_ptr<Container> c, const MediaAudioOptions& opt, const AudioLimits& limits)
      : c_(std::move(c)), pcm16_(opt.pcm16) {
    // The FFmpeg handles are raw pointers: a constructor that throws runs no destructor, so free them here.
    try {
      open(opt, limits);
    } catch (...) {
      release();
      throw;
    }
  }

  ~FfmpegAudioDecoder() override { release(); }

  const AudioStreamInfo& info() const override { return info_; }

  int64_t read(float* dst, int64_t max_frames) override {
    const int ch = info_.channels;
    int64_t n = 0;
    while (n < max_frames) {
      const int64_t avail = int64_t(pending_.size() - pos_) / ch;
      if (avail > 0) {
        const int64_t k = std::min(avail, max_frames - n);
        std::memcpy(dst + n * ch, pending_.data() + pos_, size_t(k * ch) * sizeof(float));
        pos_ += size_t(k * ch);
        n += k;
        continue;
      }
      if (done_ || !decode_some()) {
        if (!done_) finish_checks();
        done_ = true;
        break;
      }
    }
    return n;
  }

 private:
  void open(const MediaAudioOptions& opt, const AudioLimits& limits) {
    const std::string& f = c_->name();
    const std::vector<int> audio = c_->audio_streams();
    if (audio.empty()) fail(f, "no audio stream (the file has " + c_->describe_streams() + ")");
    if (opt.stream >= 0) {
      if (size_t(opt.stream) >= audio.size()) {
        std::string list;
        for (size_t i = 0; i < audio.size(); ++i) {
          if (i) list += ", ";
          list += std::to_string(i) + ": " + c_->streams()[size_t(audio[i])].describe();
        }
        fail(f, "has " + std::to_string(audio.size()) + " audio stream" + (audio.size() == 1 ? "" : "s") + " (" + list +
                    "); --audio-stream " + std::to_string(opt.stream) + " does not exist");
      }
      index_ = audio[size_t(opt.stream)];
    } else {
      index_ = pick_audio_stream(*c_);
    }
    AVStream* st = c_->stream(index_);
    const AVCodecParameters* par = st->codecpar;
    info_.source = f;
    info_.backend = "ffmpeg";
    info_.container = c_->format_name();
    info_.codec = avcodec_get_name(par->codec_id);
    info_.sample_rate = par->sample_rate;
    info_.channels = par->ch_layout.nb_channels;
    info_.stream = int(std::find(audio.begin(), audio.end(), index_) - audio.begin());
    info_.n_audio_streams = int(audio.size());
    info_.start_offset_s = c_->stream_start_s(index_);
    info_.rounding = OffsetRounding::kRound;
    declared_s_ = c_->declared_duration_s(index_);
    if (declared_s_ > 0 && info_.sample_rate > 0) info_.frames = int64_t(std::llround(declared_s_ * info_.sample_rate));
    check_header(info_, limits);  // channels, rate and length before the decoder allocates anything

    const AVCodec* codec = avcodec_find_decoder(par->codec_id);
    if (!codec) fail(f, "this FFmpeg has no decoder for the audio codec " + info_.codec);
    dec_ = avcodec_alloc_context3(codec);
    pkt_ = av_packet_alloc();
    frame_ = av_frame_alloc();
    require(dec_ && pkt_ && frame_, f, "out of memory");
    check(avcodec_parameters_to_context(dec_, par), "audio decoder parameters");
    dec_->pkt_timebase = st->time_base;
    dec_->thread_count = 1;
    check(avcodec_open2(dec_, codec, nullptr), "cannot open the " + info_.codec + " decoder");
    // Discard every other stream at the demuxer (a video's packets are never read into memory).
    for (unsigned i = 0; i < c_->fmt()->nb_streams; ++i)
      if (int(i) != index_) c_->fmt()->streams[i]->discard = AVDISCARD_ALL;

    // The first frame tells the true rate and channels (HE-AAC and others only know after decoding).
    if (decode_some()) {
      info_.sample_rate = out_rate_;
      info_.channels = out_layout_.nb_channels;
      if (declared_s_ > 0) info_.frames = int64_t(std::llround(declared_s_ * info_.sample_rate));
      check_header(info_, limits);
    }
  }

  void release() {
    swr_free(&swr_);
    av_frame_free(&frame_);
    av_packet_free(&pkt_);
    avcodec_free_context(&dec_);
    av_channel_layout_uninit(&out_layout_);
    av_channel_layout_uninit(&swr_in_layout_);
  }

  void check(int rc, const std::string& what) {
    if (rc < 0) fail(c_->name(), what + ": " + av_error_string(rc));
  }

  void damaged(const std::string& what) {
    // A stray bad packet is tolerated (as ffmpeg does); a file that is mostly damage is not.
    ++corrupt_;
    if (corrupt_ > 3 && corrupt_ * 100 > packets_)
      fail(c_->name(), "damaged audio: " + std::to_string(corrupt_) + " of " + std::to_string(packets_) +
                           " packets cannot be decoded (" + what + ")");
  }

  // Decodes until at least one converted frame is pending; false at the end of the stream.
  bool decode_some() {
    pending_.clear();
    pos_ = 0;
    for (;;) {
      int rc = avcodec_receive_frame(dec_, frame_);
      if (rc == 0) {
        convert();
        av_frame_unref(frame_);
        if (!pending_.empty()) return true;
        continue;
      }
      if (rc == AVERROR_EOF) return false;
      if (rc != AVERROR(EAGAIN)) {
        damaged(av_error_string(rc));
        continue;
      }
      if (eof_sent_) return false;
      rc = av_read_frame(c_->fmt(), pkt_);
      if (rc == AVERROR_EOF) {
        eof_sent_ = true;
        check(avcodec_send_packet(dec_, nullptr), "audio decoder flush");
        continue;
      }
      if (rc < 0) fail(c_->name(), "cannot read the file (truncated or damaged?): " + av_error_string(rc));
      if (pkt_->stream_index != index_) {
        av_packet_unref(pkt_);
        continue;
      }
      ++packets_;
      if (pkt_->flags & AV_PKT_FLAG_CORRUPT) damaged("corrupt packet");
      rc = avcodec_send_packet(dec_, pkt_);
      av_packet_unref(pkt_);
      if (rc < 0 && rc != AVERROR(EAGAIN)) damaged(av_error_string(rc));
    }
  }

  // The decoded frame → interleaved float32 at the first frame's rate and layout.
  void convert() {
    const int n_in = frame_->nb_samples;
    if (n_in <= 0) return;
    if (n_in > kMaxFrameSamples) {
      damaged("oversized frame");
      return;
    }
    if (!swr_ || frame_->format != swr_in_fmt_ || frame_->sample_rate != swr_in_rate_ ||
        av_channel_layout_compare(&frame_->ch_layout, &swr_in_layout_) != 0) {
      if (out_rate_ == 0) {  // the first frame fixes the output format
        require(frame_->sample_rate > 0 && frame_->ch_layout.nb_channels > 0, c_->name(), "audio frame without rate or channels");
        out_rate_ = frame_->sample_rate;
        check(av_channel_layout_copy(&out_layout_, &frame_->ch_layout), "channel layout");
      }
      swr_free(&swr_);
      check(swr_alloc_set_opts2(&swr_, &out_layout_, pcm16_ ? AV_SAMPLE_FMT_S16 : AV_SAMPLE_FMT_FLT, out_rate_,
                                &frame_->ch_layout, AVSampleFormat(frame_->format), frame_->sample_rate, 0, nullptr),
            "audio converter");
      check(swr_init(swr_), "audio converter");
      swr_in_fmt_ = frame_->format;
      swr_in_rate_ = frame_->sample_rate;
      av_channel_layout_uninit(&swr_in_layout_);
      check(av_channel_layout_copy(&swr_in_layout_, &frame_->ch_layout), "channel layout");
    }
    const int ch = out_layout_.nb_channels;
    const int cap = swr_get_out_samples(swr_, n_in) + 32;
    check(cap, "audio converter");
    int got;
    if (pcm16_) {
      s16_.resize(size_t(cap) * size_t(ch));
      uint8_t* out[1] = {reinterpret_cast<uint8_t*>(s16_.data())};
      got = swr_convert(swr_, out, cap, const_cast<const uint8_t**>(frame_->extended_data), n_in);
      check(got, "audio conversion");
      // librosa's buf_to_float: int16 → float32, times float32(1/32768).
      pending_.resize(size_t(got) * size_t(ch));
      for (size_t i = 0; i < pending_.size(); ++i) pending_[i] = float(s16_[i]) * (1.0f / 32768.0f);
    } else {
      pending_.resize(size_t(cap) * size_t(ch));
      uint8_t* out[1] = {reinterpret_cast<uint8_t*>(pending_.data())};
      got = swr_convert(swr_, out, cap, const_cast<const uint8_t**>(frame_->extended_data), n_in);
      check(got, "audio conversion");
      pending_.resize(size_t(got) * size_t(ch));
    }
    decoded_ += got;
  }

  // At the end of the stream: a file shorter than its header says is truncated.
  void finish_checks() {
    AVIOContext* pb = c_->fmt()->pb;
    if (pb && pb->error < 0) fail(c_->name(), "read error: " + av_error_string(pb->error));
    if (declared_s_ > 0 && out_rate_ > 0) {
      const double got = double(decoded_) / out_rate_;
      if (got + 0.5 + 0.02 * declared_s_ < declared_s_) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "truncated: the audio ends at %.2f s, the file declares %.2f s", got, declared_s_);
        fail(c_->name(), buf);
      }
    }
  }

  std::unique_ptr<Container> c_;
  bool pcm16_;
  int index_ = -1;
  AudioStreamInfo info_;
  AVCodecContext* dec_ = nullptr;
  AVPacket* pkt_ = nullptr;
  AVFrame* frame_ = nullptr;
  SwrContext* swr_ = nullptr;
  int swr_in_fmt_ = -1, swr_in_rate_ = 0, out_rate_ = 0;
  AVChannelLayout swr_in_layout_{}, out_layout_{};
  std::vector<float> pending_;
  std::vector<int16_t> s16_;
  size_t pos_ = 0;
  bool eof_sent_ = false, done_ = false;
  int64_t decoded_ = 0, packets_ = 0, corrupt_ = 0;
  double declared_s_ = -1;
};

}  // namespace

AudioBackend parse_audio_backend(const std::string& s, const std::string& where) {
  if (s == "auto") return AudioBackend::kAuto;
  if (s == "sndfile" || s == "libsndfile") return AudioBackend::kSndfile;
  if (s == "ffmpeg") return AudioBackend::kFfmpeg;
  fail(where, "expected auto, sndfile or ffmpeg, got '" + s + "'");
}

const char* audio_backend_name(AudioBackend b) {
  switch (b) {
    case AudioBackend::kAuto: return "auto";
    case AudioBackend::kSndfile: return "sndfile";
    case AudioBackend::kFfmpeg: return "ffmpeg";
  }
  return "?";
}

std::unique_ptr<AudioDecoder> open_ffmpeg_audio(const std::string& path, const MediaAudioOptions& opt,
                                               const AudioLimits& limits) {
  return std::make_unique<FfmpegAudioDecoder>(Container::open(path), opt, limits);
}

std::unique_ptr<AudioDecoder> open_ffmpeg_audio_bytes(std::string bytes, const std::string& name,
                                                     const MediaAudioOptions& opt, const AudioLimits& limits) {
  return std::make_unique<FfmpegAudioDecoder>(Container::open_bytes(std::move(bytes), name), opt, limits);
}

std::unique_ptr<AudioDecoder> open_media_audio(const std::string& path, const MediaAudioOptions& opt,
                                              const AudioLimits& limits) {
  if (opt.backend == AudioBackend::kSndfile) {
    require(opt.stream <= 0, path, "libsndfile reads one audio stream; --audio-stream needs the ffmpeg backend");
    return open_sndfile(path, limits);
  }
  if (opt.backend == AudioBackend::kAuto && opt.stream <= 0) {
    // libsndfile is what soundfile (librosa 0.8.1) used for these formats: exact, and it is faster
    // (docs: src/audio/README.md). A length of 0 frames is libsndfile not knowing it (e.g. a streamed
    // FLAC); FFmpeg decodes those.
    if (auto s = try_open_sndfile(path, SndfileFormats::kSoundfile2021)) {
      if (s->info().frames != 0) {
        check_header(s->info(), limits);
        return s;
      }
    }
  }
  return open_ffmpeg_audio(path, opt, limits);
}

std::unique_ptr<AudioReader> open_audio_input(const AudioInput& in) {
  return std::make_unique<AudioReader>(open_media_audio(in.path, in.media, in.read.limits), in.read);
}

std::vector<float> load_audio_input(const AudioInput& in, AudioStreamInfo* info) {
  auto r = open_audio_input(in);
  std::vector<float> x = r->read_all();
  print_reader_warnings(in, r->info());
  if (info) *info = r->info();
  return x;
}

void print_reader_warnings(const AudioInput& in, const AudioStreamInfo& info) {
  for (const auto& w : info.warnings) std::fprintf(stderr, "warning: %s: %s\n", in.path.c_str(), w.c_str());
}

nlohmann::json audio_input_json(const AudioInput& in, const AudioStreamInfo& info) {
  nlohmann::json j = {{"file", in.path},
                      {"stream", info.stream},
                      {"n_audio_streams", info.n_audio_streams},
                      {"start", in.read.window.start_s},
                      {"backend", info.backend},
                      {"container", info.container},
                      {"codec", info.codec},
                      {"native_sample_rate", info.sample_rate},
                      {"native_channels", info.channels},
                      {"resampler", resampler_name(in.read.resampler)}};
  if (info.backend == "ffmpeg") j["pcm16"] = in.media.pcm16;
  if (in.read.window.duration_s >= 0) j["duration"] = in.read.window.duration_s;
  if (!info.warnings.empty()) j["warnings"] = info.warnings;
  return j;
}

}  // namespace ha2g::media
