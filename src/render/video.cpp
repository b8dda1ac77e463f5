// FFmpeg MP4 writer and the side-by-side skeleton video renderer (see video.h).
#include "render/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "audio/features.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/progress.h"

namespace ha2g {
namespace {

std::string av_err(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

}  // namespace

AudioSource audio_from_buffer(const float* samples, int64_t n) { return samples_from_memory(samples, n); }

struct VideoWriter::Impl {
  std::string path, tmp;
  int width = 0, height = 0;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* vctx = nullptr;
  AVCodecContext* actx = nullptr;
  AVStream* vst = nullptr;
  AVStream* ast = nullptr;
  SwsContext* sws = nullptr;
  SwrContext* swr = nullptr;
  AVFrame* vframe = nullptr;
  AVFrame* aframe = nullptr;
  AVPacket* pkt = nullptr;
  AudioSource audio;
  int in_rate = 0;
  double fps = 15;
  int64_t n_video = 0;           // frames sent
  int64_t audio_in = 0;          // input samples consumed
  int64_t audio_pts = 0;         // encoder samples sent
  bool audio_done = false, finished = false, header_written = false;
  std::vector<float> pending;    // converted samples (encoder rate) not yet in a frame
  std::string vname, aname;

  ~Impl() {
    av_frame_free(&vframe);
    av_frame_free(&aframe);
    av_packet_free(&pkt);
    sws_freeContext(sws);
    swr_free(&swr);
    avcodec_free_context(&vctx);
    avcodec_free_context(&actx);
    if (fmt) {
      if (fmt->pb) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
    }
    if (!finished && !tmp.empty()) std::remove(tmp.c_str());
  }

  void check(int rc, const std::string& what) {
    if (rc < 0) fail(path, what + ": " + av_err(rc));
  }

  // Drains encoder packets into the muxer.
  void drain(AVCodecContext* ctx, AVStream* st) {
    for (;;) {
      int rc = avcodec_receive_packet(ctx, pkt);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
      check(rc, "encoding failed");
      av_packet_rescale_ts(pkt, ctx->time_base, st->time_base);
      pkt->stream_index = st->index;
      check(av_interleaved_write_frame(fmt, pkt), "cannot write to the file");
    }
  }

  void send_audio_frame(const float* s, int n) {
    check(av_frame_make_writable(aframe), "audio frame");
    aframe->nb_samples = n;
    // Mono: planar and packed float have the same layout.
    std::memcpy(aframe->data[0], s, size_t(n) * sizeof(float));
    aframe->pts = audio_pts;
    audio_pts += n;
    check(avcodec_send_frame(actx, aframe), "audio encoding failed");
    drain(actx, ast);
  }

  // Pulls input audio until the encoder has `target` samples (or the audio ends); `final` also encodes the
  // last partial frame.
  void feed_audio(int64_t target_out, bool final) {
    if (!actx) return;
    const int fs = actx->frame_size > 0 ? actx->frame_size : 1024;
    std::vector<float> in(4096), out;
    while (!audio_done && audio_pts + int64_t(pending.size()) < target_out) {
      int64_t got = audio(in.data(), int64_t(in.size()));
      const uint8_t* src[1] = {reinterpret_cast<const uint8_t*>(in.data())};
      int cap = swr_get_out_samples(swr, int(std::max<int64_t>(got, 0))) + 16;
      out.resize(size_t(std::max(cap, 1)));
      uint8_t* dst[1] = {reinterpret_cast<uint8_t*>(out.data())};
      int n = got > 0 ? swr_convert(swr, dst, cap, src, int(got)) : swr_convert(swr, dst, cap, nullptr, 0);
      check(n, "audio resampling failed");
      pending.insert(pending.end(), out.begin(), out.begin() + n);
      if (got <= 0) audio_done = true;
      audio_in += std::max<int64_t>(got, 0);
    }
    size_t off = 0;
    while (pending.size() - off >= size_t(fs)) {
      send_audio_frame(pending.data() + off, fs);
      off += size_t(fs);
    }
    if (final && pending.size() > off) {
      send_audio_frame(pending.data() + off, int(pending.size() - off));
      off = pending.size();
    }
    pending.erase(pending.begin(), pending.begin() + long(off));
  }
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, double fps, int audio_rate,
                         AudioSource audio, const VideoOptions& opt)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  require(width >= 16 && height >= 16 && width <= 8192 && height <= 8192 && width % 2 == 0 && height % 2 == 0,
          path, "video size must be even and between 16 and 8192 pixels");
  require(fps > 0 && fps <= 240, path, "bad frame rate");
  require(audio_rate >= 0 && audio_rate <= 384000, path, "bad audio sample rate");
  m.width = width;
  m.height = height;
  m.fps = fps;
  m.tmp = temp_path_for(path);
  av_log_set_level(AV_LOG_ERROR);

  m.check(avformat_alloc_output_context2(&m.fmt, nullptr, "mp4", m.tmp.c_str()), "cannot create an MP4 muxer");

  // Video encoder.
  const AVCodec* vc = nullptr;
  if (opt.codec == "auto" || opt.codec == "h264") vc = avcodec_find_encoder_by_name("libx264");
  if (!vc && opt.codec == "h264") fail(path, "this FFmpeg has no libx264 H.264 encoder (use --codec mpeg4)");
  if (!vc) vc = avcodec_find_encoder(AV_CODEC_ID_MPEG4);
  require(vc != nullptr, path, "this FFmpeg has neither an H.264 nor an MPEG-4 encoder");
  require(opt.codec == "auto" || opt.codec == "h264" || opt.codec == "mpeg4", "--codec",
          "expected auto, h264 or mpeg4, got '" + opt.codec + "'");
  m.vname = vc->name;
  m.vst = avformat_new_stream(m.fmt, nullptr);
  m.vctx = avcodec_alloc_context3(vc);
  require(m.vst && m.vctx, path, "out of memory");
  AVRational tb = av_d2q(1.0 / fps, 100000);
  m.vctx->width = width;
  m.vctx->height = height;
  m.vctx->time_base = tb;
  m.vctx->framerate = av_inv_q(tb);
  m.vctx->pix_fmt = AV_PIX_FMT_YUV420P;
  m.vctx->gop_size = int(std::lround(fps * 2));
  if (m.vname == "libx264") {
    av_opt_set(m.vctx->priv_data, "preset", "veryfast", 0);
    av_opt_set(m.vctx->priv_data, "crf", std::to_string(opt.crf).c_str(), 0);
  } else {
    m.vctx->bit_rate = opt.mpeg4_bitrate;
    m.vctx->max_b_frames = 0;
  }
  if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER) m.vctx->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  m.check(avcodec_open2(m.vctx, vc, nullptr), "cannot open the " + m.vname + " encoder");
  m.check(avcodec_parameters_from_context(m.vst->codecpar, m.vctx), "video stream parameters");
  m.vst->time_base = tb;

  // Audio encoder (AAC; FFmpeg's native one supports the 16 kHz of our input directly).
  if (audio_rate > 0 && audio) {
    const AVCodec* ac = avcodec_find_encoder(AV_CODEC_ID_AAC);
    require(ac != nullptr, path, "this FFmpeg has no AAC encoder");
    m.aname = ac->name;
    m.ast = avformat_new_stream(m.fmt, nullptr);
    m.actx = avcodec_alloc_context3(ac);
    require(m.ast && m.actx, path, "out of memory");
    int out_rate = 0;
    for (const int* r = ac->supported_samplerates; r && *r; ++r)
      if (*r == audio_rate) out_rate = audio_rate;
    if (!ac->supported_samplerates) out_rate = audio_rate;
    if (!out_rate) out_rate = 48000;
    AVSampleFormat sf = AV_SAMPLE_FMT_FLTP;
    bool has_fltp = false;
    for (const AVSampleFormat* f = ac->sample_fmts; f && *f != AV_SAMPLE_FMT_NONE; ++f)
      has_fltp |= (*f == AV_SAMPLE_FMT_FLTP || *f == AV_SAMPLE_FMT_FLT);
    require(has_fltp || !ac->sample_fmts, path, "the AAC encoder does not take float samples");
    if (ac->sample_fmts) {
      for (const AVSampleFormat* f = ac->sample_fmts; *f != AV_SAMPLE_FMT_NONE; ++f)
        if (*f == AV_SAMPLE_FMT_FLTP || *f == AV_SAMPLE_FMT_FLT) {
          sf = *f;
          break;
        }
    }
    m.actx->sample_fmt = sf;
    m.actx->sample_rate = out_rate;
    m.actx->bit_rate = opt.audio_bitrate;
    av_channel_layout_default(&m.actx->ch_layout, 1);
    m.actx->time_base = AVRational{1, out_rate};
    if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER) m.actx->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    m.check(avcodec_open2(m.actx, ac, nullptr), "cannot open the AAC encoder");
    m.check(avcodec_parameters_from_context(m.ast->codecpar, m.actx), "audio stream parameters");
    m.ast->time_base = m.actx->time_base;
    AVChannelLayout mono;
    av_channel_layout_default(&mono, 1);
    m.check(swr_alloc_set_opts2(&m.swr, &m.actx->ch_layout, sf, out_rate, &mono, AV_SAMPLE_FMT_FLT, audio_rate, 0,
                                nullptr),
            "audio resampler");
    m.check(swr_init(m.swr), "audio resampler");
    m.aframe = av_frame_alloc();
    require(m.aframe != nullptr, path, "out of memory");
    m.aframe->format = sf;
    m.aframe->sample_rate = out_rate;
    m.check(av_channel_layout_copy(&m.aframe->ch_layout, &m.actx->ch_layout), "audio frame");
    m.aframe->nb_samples = m.actx->frame_size > 0 ? m.actx->frame_size : 1024;
    m.check(av_frame_get_buffer(m.aframe, 0), "audio frame");
    m.audio = std::move(audio);
    m.in_rate = audio_rate;
  }

  m.vframe = av_frame_alloc();
  m.pkt = av_packet_alloc();
  require(m.vframe && m.pkt, path, "out of memory");
  m.vframe->format = AV_PIX_FMT_YUV420P;
  m.vframe->width = width;
  m.vframe->height = height;
  m.check(av_frame_get_buffer(m.vframe, 0), "video frame");
  // cairo ARGB32 is native-endian 0xAARRGGBB = FFmpeg's RGB32.
  m.sws = sws_getContext(width, height, AV_PIX_FMT_RGB32, width, height, AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr,
                         nullptr, nullptr);
  require(m.sws != nullptr, path, "cannot create the colour converter");

  int rc = avio_open(&m.fmt->pb, m.tmp.c_str(), AVIO_FLAG_WRITE);
  if (rc < 0) fail(path, "cannot create the file: " + av_err(rc));
  m.check(avformat_write_header(m.fmt, nullptr), "cannot write the MP4 header");
  m.header_written = true;
}

VideoWriter::~VideoWriter() = default;

const std::string& VideoWriter::video_codec_name() const { return impl_->vname; }
const std::string& VideoWriter::audio_codec_name() const { return impl_->aname; }

void VideoWriter::add_frame(const uint8_t* argb, int stride) {
  Impl& m = *impl_;
  require(!m.finished, m.path, "video already finished");
  require(stride >= 4 * m.width, m.path, "frame stride too small");
  m.check(av_frame_make_writable(m.vframe), "video frame");
  const uint8_t* src[1] = {argb};
  int src_stride[1] = {stride};
  sws_scale(m.sws, src, src_stride, 0, m.height, m.vframe->data, m.vframe->linesize);
  m.vframe->pts = m.n_video++;
  m.check(avcodec_send_frame(m.vctx, m.vframe), "video encoding failed");
  m.drain(m.vctx, m.vst);
  // Keep the audio in step with the video so the muxer interleaves without buffering the whole track.
  if (m.actx) m.feed_audio(int64_t(std::ceil(double(m.n_video) / m.fps * m.actx->sample_rate)), false);
}

void VideoWriter::finish() {
  Impl& m = *impl_;
  require(!m.finished, m.path, "video already finished");
  require(m.n_video > 0, m.path, "no video frames");
  if (m.actx) {
    m.feed_audio(INT64_MAX, true);
    m.check(avcodec_send_frame(m.actx, nullptr), "audio flush");
    m.drain(m.actx, m.ast);
  }
  m.check(avcodec_send_frame(m.vctx, nullptr), "video flush");
  m.drain(m.vctx, m.vst);
  m.check(av_write_trailer(m.fmt), "cannot finish the MP4");
  m.check(avio_closep(&m.fmt->pb), "cannot close the file");
  rename_atomic(m.tmp, m.path);
  m.finished = true;
}

void render_video(const std::string& path, const std::vector<const Motion*>& motions,
                  const std::vector<std::string>& captions, int audio_rate, AudioSource audio, const DrawOptions& draw,
                  const VideoOptions& video, bool progress) {
  require(!motions.empty(), path, "nothing to render");
  int64_t T = 0;
  double fps = motions[0]->fps;
  for (const Motion* m : motions) {
    require(m && m->skeleton && m->n_frames() > 0, path, "a motion has no frames");
    require(std::fabs(m->fps - fps) < 1e-9, path, "side-by-side motions must have the same frame rate");
    T = std::max(T, m->n_frames());
  }
  const int panels = int(motions.size());
  const int W = draw.width * panels, H = draw.height;
  require(draw.width % 2 == 0 && draw.height % 2 == 0 && W <= 8192, path, "video size must be even and ≤ 8192");
  cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H);
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> guard(surf, cairo_surface_destroy);
  require(cairo_surface_status(surf) == CAIRO_STATUS_SUCCESS, path, "cairo could not create an image");
  uint8_t* px = cairo_image_surface_get_data(surf);
  const int stride = cairo_image_surface_get_stride(surf);
  const Framing f = fit_framing(motions, draw);

  VideoWriter w(path, W, H, fps, audio_rate, std::move(audio), video);
  Progress bar("render", T, progress);
  for (int64_t t = 0; t < T; ++t) {
    cairo_surface_flush(surf);
    for (int p = 0; p < panels; ++p) {
      const Motion& m = *motions[size_t(p)];
      draw_frame(px, stride, p * draw.width, m, std::min(t, m.n_frames() - 1), f, draw,
                 p < int(captions.size()) ? captions[size_t(p)] : "");
    }
    cairo_surface_mark_dirty(surf);
    w.add_frame(px, stride);
    bar.step();
  }
  w.finish();
  bar.finish();
}

}  // namespace ha2g
