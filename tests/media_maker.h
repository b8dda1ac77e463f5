// Test helper (also used for the fuzz seeds): writes media files with the FFmpeg libraries — any muxer,
// any number of audio tracks of any encoder, an optional synthetic video track — so tests make their
// inputs at test time instead of shipping them.
#pragma once
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/audio_fifo.h>
#include <libavutil/channel_layout.h>
#include <libavutil/display.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace ha2g::test {

struct AudioTrack {
  std::string encoder = "aac";  // aac, libmp3lame, libopus, libvorbis, flac, pcm_s16le, ...
  std::vector<float> samples;   // interleaved, `channels` per frame
  int sample_rate = 16000, channels = 1;
  int64_t bit_rate = 96000;
  std::string language;
};

struct VideoTrack {
  std::string encoder = "libx264";  // or mpeg4
  int width = 160, height = 120, fps = 25;
  int64_t frames = 25;
  std::function<uint32_t(int64_t)> colour = [](int64_t) { return 0x4080c0u; };  // 0xRRGGBB of frame k
  int rotation = 0;  // display-matrix angle to store (av_display_rotation_set: degrees counterclockwise)
};

namespace maker_detail {

inline void check(int rc, const std::string& what) {
  if (rc < 0) {
    char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
    av_strerror(rc, buf, sizeof buf);
    throw std::runtime_error("media_maker: " + what + ": " + buf);
  }
}

// One output stream: its encoder, the converter into the encoder's format, and the input position.
struct Stream {
  const AudioTrack* audio = nullptr;  // one of the two is set
  const VideoTrack* video = nullptr;
  AVCodecContext* ctx = nullptr;
  AVStream* st = nullptr;
  AVFrame* frame = nullptr;
  int64_t next_pts = 0, fed = 0;
  SwrContext* swr = nullptr;  // audio: interleaved float → the encoder's sample format and rate
  AVAudioFifo* fifo = nullptr;
  SwsContext* sws = nullptr;  // video: RGB32 → YUV420P
  ~Stream() {
    av_frame_free(&frame);
    if (fifo) av_audio_fifo_free(fifo);
    swr_free(&swr);
    sws_freeContext(sws);
    avcodec_free_context(&ctx);
  }
};

inline void drain(AVFormatContext* fmt, Stream& s, AVPacket* pkt) {
  for (;;) {
    int rc = avcodec_receive_packet(s.ctx, pkt);
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
    check(rc, "encode");
    av_packet_rescale_ts(pkt, s.ctx->time_base, s.st->time_base);
    pkt->stream_index = s.st->index;
    check(av_interleaved_write_frame(fmt, pkt), "write");
  }
}

// The encoder `name` for a new stream of `fmt`.
inline const AVCodec* new_stream(AVFormatContext* fmt, Stream& s, const std::string& name) {
  const AVCodec* c = avcodec_find_encoder_by_name(name.c_str());
  if (!c) throw std::runtime_error("media_maker: no encoder " + name);
  s.st = avformat_new_stream(fmt, nullptr);
  s.ctx = avcodec_alloc_context3(c);
  if (!s.st || !s.ctx) throw std::runtime_error("media_maker: out of memory");
  return c;
}

inline void open_audio(AVFormatContext* fmt, Stream& s, const AudioTrack& t) {
  s.audio = &t;
  const AVCodec* c = new_stream(fmt, s, t.encoder);
  int rate = t.sample_rate;
  if (c->supported_samplerates) {
    int best = c->supported_samplerates[0];
    for (const int* r = c->supported_samplerates; *r; ++r)
      if (std::abs(*r - t.sample_rate) < std::abs(best - t.sample_rate)) best = *r;
    rate = best;
  }
  s.ctx->sample_fmt = c->sample_fmts ? c->sample_fmts[0] : AV_SAMPLE_FMT_FLTP;
  s.ctx->sample_rate = rate;
  av_channel_layout_default(&s.ctx->ch_layout, t.channels);
  s.ctx->time_base = AVRational{1, rate};
  if (t.bit_rate > 0) s.ctx->bit_rate = t.bit_rate;
  if (fmt->oformat->flags & AVFMT_GLOBALHEADER) s.ctx->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  check(avcodec_open2(s.ctx, c, nullptr), "open " + t.encoder);
  check(avcodec_parameters_from_context(s.st->codecpar, s.ctx), "audio parameters");
  s.st->time_base = s.ctx->time_base;
  if (!t.language.empty()) av_dict_set(&s.st->metadata, "language", t.language.c_str(), 0);
  AVChannelLayout in;
  av_channel_layout_default(&in, t.channels);
  check(swr_alloc_set_opts2(&s.swr, &s.ctx->ch_layout, s.ctx->sample_fmt, rate, &in, AV_SAMPLE_FMT_FLT, t.sample_rate, 0,
                            nullptr),
        "swr");
  check(swr_init(s.swr), "swr init");
  s.fifo = av_audio_fifo_alloc(s.ctx->sample_fmt, t.channels, 4096);
  s.frame = av_frame_alloc();
}

inline void open_video(AVFormatContext* fmt, Stream& s, const VideoTrack& v) {
  s.video = &v;
  const AVCodec* c = new_stream(fmt, s, v.encoder);
  s.ctx->width = v.width;
  s.ctx->height = v.height;
  s.ctx->time_base = AVRational{1, v.fps};
  s.ctx->framerate = AVRational{v.fps, 1};
  s.ctx->pix_fmt = AV_PIX_FMT_YUV420P;
  s.ctx->gop_size = v.fps;
  if (v.encoder == "libx264") av_opt_set(s.ctx->priv_data, "preset", "ultrafast", 0);
  if (fmt->oformat->flags & AVFMT_GLOBALHEADER) s.ctx->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  check(avcodec_open2(s.ctx, c, nullptr), "open " + v.encoder);
  check(avcodec_parameters_from_context(s.st->codecpar, s.ctx), "video parameters");
  s.st->time_base = s.ctx->time_base;
  s.st->avg_frame_rate = AVRational{v.fps, 1};
  if (v.rotation != 0) {
    auto* m = reinterpret_cast<int32_t*>(av_stream_new_side_data(s.st, AV_PKT_DATA_DISPLAYMATRIX, 9 * sizeof(int32_t)));
    av_display_rotation_set(m, double(v.rotation));
  }
  s.sws = sws_getContext(v.width, v.height, AV_PIX_FMT_RGB32, v.width, v.height, AV_PIX_FMT_YUV420P, SWS_BILINEAR,
                         nullptr, nullptr, nullptr);
  s.frame = av_frame_alloc();
  s.frame->format = AV_PIX_FMT_YUV420P;
  s.frame->width = v.width;
  s.frame->height = v.height;
  check(av_frame_get_buffer(s.frame, 0), "video frame");
}

inline void send_audio(AVFormatContext* fmt, Stream& s, int k, AVPacket* pkt) {
  const int fs = s.ctx->frame_size > 0 ? s.ctx->frame_size : 1024;
  const bool variable = (s.ctx->codec->capabilities & AV_CODEC_CAP_VARIABLE_FRAME_SIZE) != 0 || s.ctx->frame_size == 0;
  av_frame_unref(s.frame);
  s.frame->format = s.ctx->sample_fmt;
  s.frame->nb_samples = variable ? k : fs;  // a short last frame is padded with silence when the codec needs it
  s.frame->sample_rate = s.ctx->sample_rate;
  check(av_channel_layout_copy(&s.frame->ch_layout, &s.ctx->ch_layout), "layout");
  check(av_frame_get_buffer(s.frame, 0), "audio frame");
  av_samples_set_silence(s.frame->extended_data, 0, s.frame->nb_samples, s.ctx->ch_layout.nb_channels, s.ctx->sample_fmt);
  av_audio_fifo_read(s.fifo, reinterpret_cast<void**>(s.frame->extended_data), k);
  s.frame->pts = s.next_pts;
  s.next_pts += s.frame->nb_samples;
  check(avcodec_send_frame(s.ctx, s.frame), "send audio");
  drain(fmt, s, pkt);
}

// Converts `n` input frames (nullptr: flush the converter) into the FIFO; returns how many came out.
inline int convert_audio(Stream& s, const float* x, int64_t n) {
  const int cap = swr_get_out_samples(s.swr, int(n)) + 64;
  AVFrame* tmp = av_frame_alloc();
  tmp->format = s.ctx->sample_fmt;
  tmp->nb_samples = cap;
  check(av_channel_layout_copy(&tmp->ch_layout, &s.ctx->ch_layout), "layout");
  check(av_frame_get_buffer(tmp, 0), "tmp frame");
  const uint8_t* in[1] = {reinterpret_cast<const uint8_t*>(x)};
  int got = x ? swr_convert(s.swr, tmp->extended_data, cap, in, int(n)) : swr_convert(s.swr, tmp->extended_data, cap, nullptr, 0);
  check(got, "swr convert");
  if (got > 0) av_audio_fifo_write(s.fifo, reinterpret_cast<void**>(tmp->extended_data), got);
  av_frame_free(&tmp);
  return got;
}

// Encodes the track's input up to frame `upto` (its own rate); `final` also flushes the converter and
// the last partial frame.
inline void feed_audio(AVFormatContext* fmt, Stream& s, int64_t upto, bool final, AVPacket* pkt) {
  const AudioTrack& t = *s.audio;
  const int64_t total = int64_t(t.samples.size()) / t.channels;
  upto = std::min(upto, total);
  const int fs = s.ctx->frame_size > 0 ? s.ctx->frame_size : 1024;
  while (s.fed < upto) {
    const int64_t n = std::min<int64_t>(4096, upto - s.fed);
    convert_audio(s, t.samples.data() + s.fed * t.channels, n);
    s.fed += n;
    while (av_audio_fifo_size(s.fifo) >= fs) send_audio(fmt, s, fs, pkt);
  }
  if (!final) return;
  while (convert_audio(s, nullptr, 0) > 0) {
  }
  while (av_audio_fifo_size(s.fifo) > 0) send_audio(fmt, s, std::min(fs, av_audio_fifo_size(s.fifo)), pkt);
}

inline void feed_video(AVFormatContext* fmt, Stream& s, int64_t upto, AVPacket* pkt) {
  const VideoTrack& v = *s.video;
  std::vector<uint32_t> rgb(size_t(v.width) * size_t(v.height));
  while (s.next_pts < std::min(upto, v.frames)) {
    const uint32_t c = v.colour(s.next_pts) | 0xff000000u;
    std::fill(rgb.begin(), rgb.end(), c);
    check(av_frame_make_writable(s.frame), "writable");
    const uint8_t* src[1] = {reinterpret_cast<const uint8_t*>(rgb.data())};
    int stride[1] = {4 * v.width};
    sws_scale(s.sws, src, stride, 0, v.height, s.frame->data, s.frame->linesize);
    s.frame->pts = s.next_pts++;
    check(avcodec_send_frame(s.ctx, s.frame), "send video");
    drain(fmt, s, pkt);
  }
}

}  // namespace maker_detail

// Writes `path` with the muxer `format` ("ipod" = m4a, "mp4", "mov", "matroska", "webm", "mp3", "ogg",
// "flac", "wav", ...). Throws std::runtime_error on failure.
inline void write_media(const std::string& path, const std::string& format, const std::vector<AudioTrack>& audio,
                        const VideoTrack* video = nullptr, bool faststart = false) {
  using namespace maker_detail;
  av_log_set_level(AV_LOG_ERROR);  // the encoders' statistics lines are not test output
  AVFormatContext* fmt = nullptr;
  check(avformat_alloc_output_context2(&fmt, nullptr, format.c_str(), path.c_str()), "muxer " + format);
  std::unique_ptr<AVFormatContext, void (*)(AVFormatContext*)> guard(fmt, [](AVFormatContext* f) {
    if (f->pb) avio_closep(&f->pb);
    avformat_free_context(f);
  });
  std::vector<std::unique_ptr<Stream>> streams;
  if (video) {
    streams.push_back(std::make_unique<Stream>());
    open_video(fmt, *streams.back(), *video);
  }
  for (const auto& t : audio) {
    streams.push_back(std::make_unique<Stream>());
    open_audio(fmt, *streams.back(), t);
  }
  check(avio_open(&fmt->pb, path.c_str(), AVIO_FLAG_WRITE), "create " + path);
  AVDictionary* opts = nullptr;
  if (faststart) av_dict_set(&opts, "movflags", "+faststart", 0);
  check(avformat_write_header(fmt, &opts), "header");
  av_dict_free(&opts);
  AVPacket* pkt = av_packet_alloc();
  double longest = video ? double(video->frames) / video->fps : 0;
  for (const auto& t : audio) longest = std::max(longest, double(t.samples.size() / size_t(t.channels)) / t.sample_rate);
  // Encode in 0.1-s steps so the muxer interleaves without holding everything.
  for (double t = 0.1; t < longest + 0.1; t += 0.1)
    for (auto& s : streams) {
      if (s->video) feed_video(fmt, *s, int64_t(std::ceil(t * s->video->fps)), pkt);
      if (s->audio) feed_audio(fmt, *s, int64_t(t * s->audio->sample_rate), false, pkt);
    }
  for (auto& s : streams) {
    if (s->video) feed_video(fmt, *s, s->video->frames, pkt);
    if (s->audio) feed_audio(fmt, *s, INT64_MAX, true, pkt);
    check(avcodec_send_frame(s->ctx, nullptr), "flush");
    drain(fmt, *s, pkt);
  }
  av_packet_free(&pkt);
  check(av_write_trailer(fmt), "trailer");
}

}  // namespace ha2g::test
