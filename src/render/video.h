// MP4 output with the FFmpeg libraries: rendered skeleton frames (H.264 via libx264 when libavcodec has
// it, else MPEG-4 part 2) with the speech muxed in (AAC), written atomically.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "render/draw.h"
#include "render/motion.h"

namespace ha2g {

// Pulls up to `max` mono float samples into `dst`; returns how many (0 = end of audio).
using AudioSource = std::function<int64_t(float* dst, int64_t max)>;
// An AudioSource over a caller-owned buffer (which must outlive the writer).
AudioSource audio_from_buffer(const float* samples, int64_t n);

struct VideoOptions {
  std::string codec = "auto";  // auto (h264 if available, else mpeg4) | h264 | mpeg4
  int crf = 23;                // H.264 quality
  int64_t mpeg4_bitrate = 2'000'000;
  int64_t audio_bitrate = 96'000;
};

class VideoWriter {
 public:
  // Opens `path` (written to a temp file and renamed by finish()). `width`/`height` even, fps > 0.
  // audio_rate = 0 or no source: video only.
  VideoWriter(const std::string& path, int width, int height, double fps, int audio_rate, AudioSource audio,
              const VideoOptions& opt = {});
  ~VideoWriter();  // without finish(): removes the temp file (no partial output)
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // One frame of cairo ARGB32 pixels (width×height, `stride` bytes per row).
  void add_frame(const uint8_t* argb, int stride);
  // Encodes the remaining audio, flushes the encoders, writes the trailer, renames into place.
  void finish();
  const std::string& video_codec_name() const;  // "libx264" or "mpeg4"
  const std::string& audio_codec_name() const;  // "aac" ("" when no audio)

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Renders motions side by side (one panel each, all the length of the longest; a shorter one holds its
// last frame) with the audio, into an MP4. `captions` label the panels (may be empty). `progress`
// shows a bar.
void render_video(const std::string& path, const std::vector<const Motion*>& motions,
                  const std::vector<std::string>& captions, int audio_rate, AudioSource audio,
                  const DrawOptions& draw = {}, const VideoOptions& video = {}, bool progress = true);

}  // namespace ha2g
