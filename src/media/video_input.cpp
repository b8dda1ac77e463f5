// Video frames by time through libavformat/libavcodec/libswscale (see video_input.h).
#include "media/video_input.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/display.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/error.h"
#include "media/container.h"

namespace ha2g::media {

struct VideoReader::Impl {
  AVCodecContext* dec = nullptr;
  AVPacket* pkt = nullptr;
  AVFrame* next = nullptr;
  SwsContext* sws = nullptr;
  bool eof_sent = false;
  AVRational tb{1, 1};
  double container_start = 0;
  ~Impl() {
    sws_freeContext(sws);
    av_frame_free(&next);
    av_packet_free(&pkt);
    avcodec_free_context(&dec);
  }
};

VideoReader::VideoReader(const std::string& path, int out_height, int max_out_width)
    : c_(Container::open(path)), impl_(std::make_unique<Impl>()) {
  init(out_height, max_out_width);
}

VideoReader::VideoReader(std::unique_ptr<Container> c, int out_height, int max_out_width)
    : c_(std::move(c)), impl_(std::make_unique<Impl>()) {
  init(out_height, max_out_width);
}

VideoReader::~VideoReader() = default;

void VideoReader::init(int out_height, int max_out_width) {
  const std::string& f = c_->name();
  const std::vector<int> vids = c_->video_streams();
  if (vids.empty()) fail(f, "no video stream (the file has " + c_->describe_streams() + ")");
  int idx = av_find_best_stream(c_->fmt(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  if (std::find(vids.begin(), vids.end(), idx) == vids.end()) idx = vids[0];
  AVStream* st = c_->stream(idx);
  const AVCodecParameters* par = st->codecpar;
  info_.stream = idx;
  info_.codec = avcodec_get_name(par->codec_id);
  info_.width = par->width;
  info_.height = par->height;
  require(par->width > 0 && par->height > 0 && par->width <= 16384 && par->height <= 16384, f,
          "unusable video size " + std::to_string(par->width) + "x" + std::to_string(par->height));
  AVRational sar = av_guess_sample_aspect_ratio(c_->fmt(), st, nullptr);
  double sx = sar.num > 0 && sar.den > 0 ? av_q2d(sar) : 1.0;
  if (!(sx > 0.1 && sx < 10)) sx = 1.0;
  // The display matrix says how a phone held the camera; ffmpeg's player rotates by it, so do we.
  if (const uint8_t* m = av_stream_get_side_data(st, AV_PKT_DATA_DISPLAYMATRIX, nullptr)) {
    double r = -av_display_rotation_get(reinterpret_cast<const int32_t*>(m));
    if (std::isfinite(r)) {
      int q = int(std::lround(r / 90.0)) % 4;
      info_.rotation = ((q + 4) % 4) * 90;
    }
  }
  double dw = par->width * sx, dh = par->height;
  if (info_.rotation == 90 || info_.rotation == 270) std::swap(dw, dh);
  info_.display_aspect = dw / dh;
  const AVRational fr = st->avg_frame_rate.num > 0 && st->avg_frame_rate.den > 0 ? st->avg_frame_rate : st->r_frame_rate;
  info_.fps = fr.num > 0 && fr.den > 0 ? av_q2d(fr) : 0;
  info_.duration_s = c_->declared_duration_s(idx);
  require(out_height >= 16 && out_height <= 8192 && max_out_width >= 16, f, "bad output frame size");
  info_.out_height = out_height & ~1;
  info_.out_width = std::clamp(int(std::lround(info_.out_height * info_.display_aspect)) & ~1, 16, max_out_width & ~1);

  Impl& m = *impl_;
  const AVCodec* codec = avcodec_find_decoder(par->codec_id);
  if (!codec) fail(f, "this FFmpeg has no decoder for the video codec " + info_.codec);
  m.dec = avcodec_alloc_context3(codec);
  m.pkt = av_packet_alloc();
  m.next = av_frame_alloc();
  require(m.dec && m.pkt && m.next, f, "out of memory");
  int rc = avcodec_parameters_to_context(m.dec, par);
  if (rc >= 0) {
    m.dec->pkt_timebase = st->time_base;
    m.dec->thread_count = 2;
    rc = avcodec_open2(m.dec, codec, nullptr);
  }
  if (rc < 0) fail(f, "cannot open the " + info_.codec + " decoder: " + av_error_string(rc));
  for (unsigned i = 0; i < c_->fmt()->nb_streams; ++i)
    if (int(i) != idx) c_->fmt()->streams[i]->discard = AVDISCARD_ALL;
  m.tb = st->time_base;
  m.container_start = c_->fmt()->start_time != AV_NOPTS_VALUE ? double(c_->fmt()->start_time) / AV_TIME_BASE : 0;
  cur_.assign(size_t(info_.out_width) * size_t(info_.out_height), 0xff000000u);
}

void VideoReader::seek(double t) {
  Impl& m = *impl_;
  if (t <= 0) return;
  const int64_t ts = int64_t(std::floor((t + m.container_start) / av_q2d(m.tb)));
  if (av_seek_frame(c_->fmt(), info_.stream, ts, AVSEEK_FLAG_BACKWARD) < 0) return;  // decode from here instead
  avcodec_flush_buffers(m.dec);
  m.eof_sent = false;
  have_next_ = have_cur_ = ended_ = false;
}

bool VideoReader::decode_next() {
  Impl& m = *impl_;
  for (;;) {
    int rc = avcodec_receive_frame(m.dec, m.next);
    if (rc == 0) {
      const int64_t ts = m.next->best_effort_timestamp;
      const double step = info_.fps > 0 ? 1.0 / info_.fps : 1.0 / 30;
      next_t_ = ts != AV_NOPTS_VALUE ? double(ts) * av_q2d(m.tb) - m.container_start : last_t_ + step;
      last_t_ = next_t_;
      ++decoded_;
      return true;
    }
    if (rc == AVERROR_EOF) return false;
    if (rc != AVERROR(EAGAIN)) {
      ++corrupt_;  // a damaged picture: the previous one stays on screen
      continue;
    }
    if (m.eof_sent) return false;
    rc = av_read_frame(c_->fmt(), m.pkt);
    if (rc < 0) {  // the end, or a damaged/truncated tail: flush what the decoder holds
      m.eof_sent = true;
      avcodec_send_packet(m.dec, nullptr);
      continue;
    }
    if (m.pkt->stream_index == info_.stream) {
      ++packets_;
      if (avcodec_send_packet(m.dec, m.pkt) < 0) ++corrupt_;
    }
    av_packet_unref(m.pkt);
  }
}

void VideoReader::convert_next() {
  Impl& m = *impl_;
  const AVFrame* fr = m.next;
  const bool turn = info_.rotation == 90 || info_.rotation == 270;
  const int sw = turn ? info_.out_height : info_.out_width, sh = turn ? info_.out_width : info_.out_height;
  if (fr->width <= 0 || fr->height <= 0 || fr->width > 16384 || fr->height > 16384) return;
  m.sws = sws_getCachedContext(m.sws, fr->width, fr->height, AVPixelFormat(fr->format), sw, sh, AV_PIX_FMT_RGB32,
                               SWS_BICUBIC, nullptr, nullptr, nullptr);
  if (!m.sws) return;  // a pixel format swscale cannot read: keep the previous picture
  scaled_.resize(size_t(sw) * size_t(sh));
  uint8_t* dst[4] = {reinterpret_cast<uint8_t*>(scaled_.data()), nullptr, nullptr, nullptr};
  int dst_stride[4] = {4 * sw, 0, 0, 0};
  if (sws_scale(m.sws, fr->data, fr->linesize, 0, fr->height, dst, dst_stride) != sh) return;
  const int W = info_.out_width, H = info_.out_height;
  uint32_t* out = cur_.data();
  const uint32_t* s = scaled_.data();
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      uint32_t p;
      switch (info_.rotation) {
        case 90: p = s[size_t(sh - 1 - x) * size_t(sw) + size_t(y)]; break;
        case 180: p = s[size_t(sh - 1 - y) * size_t(sw) + size_t(sw - 1 - x)]; break;
        case 270: p = s[size_t(x) * size_t(sw) + size_t(sw - 1 - y)]; break;
        default: p = s[size_t(y) * size_t(sw) + size_t(x)];
      }
      out[size_t(y) * size_t(W) + size_t(x)] = p | 0xff000000u;
    }
  }
}

const uint32_t* VideoReader::frame_at(double t) {
  if (!have_next_ && !ended_) {
    have_next_ = decode_next();
    ended_ = !have_next_;
  }
  while (have_next_ && (!have_cur_ || next_t_ <= t + 1e-6)) {
    convert_next();
    have_cur_ = true;
    have_next_ = decode_next();
    ended_ = !have_next_;
  }
  require(have_cur_, c_->name(), "no video frame can be decoded");
  return cur_.data();
}

}  // namespace ha2g::media
