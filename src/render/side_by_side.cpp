// Source video beside the generated skeleton, with the source's audio (see side_by_side.h).
#include "render/side_by_side.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "audio/wav.h"
#include "common/error.h"
#include "common/progress.h"
#include "media/container.h"
#include "media/video_input.h"

namespace ha2g {

SideBySideReport render_side_by_side(const std::string& out, const Motion& m, const SideBySideSource& src,
                                     const SideBySideOptions& opt) {
  require(m.skeleton != nullptr && m.n_frames() > 0, out, "the motion has no frames");
  require(m.fps > 0, out, "the motion has no frame rate");
  require(!src.video.empty(), out, "no source video given");
  const int H = opt.height & ~1, SW = opt.skeleton_width & ~1;
  require(H >= 16 && H <= 4320 && SW >= 16, out, "bad panel size");
  media::VideoReader video(src.video, H, 3840);
  const int VW = video.info().out_width, W = VW + SW;
  require(W <= 8192, out, "the side-by-side frame would be wider than 8192 pixels (lower --height)");
  double fps = opt.fps > 0 ? opt.fps : video.info().fps;
  if (!(fps >= 1)) fps = 30;
  fps = std::min(fps, 60.0);
  const double seconds = double(m.n_frames()) / m.fps;
  const int64_t n_out = std::max<int64_t>(1, int64_t(std::ceil(seconds * fps - 1e-9)));

  // The source's audio over the motion's span; its first sample fixes where the video starts.
  std::shared_ptr<NativeReader> audio;
  double t0 = src.start_s;
  if (!media::Container::open(src.video)->audio_streams().empty()) {
    media::MediaAudioOptions mo;
    mo.stream = src.audio_stream;
    mo.pcm16 = false;  // playback: the decoder's own samples
    AudioWindow win{src.start_s, seconds};
    audio = std::make_shared<NativeReader>(media::open_media_audio(src.video, mo, opt.limits), opt.limits, win);
    t0 = audio->info().start_offset_s + double(audio->first_frame()) / audio->sample_rate();
  }
  AudioSource pull;
  if (audio) {
    auto buf = std::make_shared<std::vector<float>>();
    pull = [audio, buf](float* dst, int64_t max) -> int64_t {
      const int ch = audio->channels();
      if (ch == 1) return audio->read(dst, max);
      buf->resize(size_t(max) * size_t(ch));
      const int64_t got = audio->read(buf->data(), max);
      downmix_mean(buf->data(), got, ch, dst);
      return got;
    };
  }

  cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H);
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> guard(surf, cairo_surface_destroy);
  require(cairo_surface_status(surf) == CAIRO_STATUS_SUCCESS, out, "cairo could not create an image");
  uint8_t* px = cairo_image_surface_get_data(surf);
  const int stride = cairo_image_surface_get_stride(surf);
  DrawOptions d = opt.draw;
  d.width = SW;
  d.height = H;
  const Framing framing = fit_framing({&m}, d);

  VideoWriter w(out, W, H, fps, audio ? audio->sample_rate() : 0, pull, opt.video);
  video.seek(t0);
  Progress bar("render", n_out, opt.progress);
  for (int64_t i = 0; i < n_out; ++i) {
    const double t = double(i) / fps;
    const uint32_t* frame = video.frame_at(t0 + t);
    cairo_surface_flush(surf);
    for (int y = 0; y < H; ++y) std::memcpy(px + size_t(y) * size_t(stride), frame + size_t(y) * size_t(VW), size_t(VW) * 4);
    const int64_t k = std::min<int64_t>(m.n_frames() - 1, int64_t(std::floor(t * m.fps + 1e-6)));
    draw_frame(px, stride, VW, m, k, framing, d, opt.caption);
    cairo_surface_mark_dirty(surf);
    w.add_frame(px, stride);
    bar.step();
  }
  w.finish();
  bar.finish();
  SideBySideReport r;
  r.frames = n_out;
  r.fps = fps;
  r.seconds = double(n_out) / fps;
  r.width = W;
  r.height = H;
  r.video_width = VW;
  r.audio = audio != nullptr;
  return r;
}

}  // namespace ha2g
