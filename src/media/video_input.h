// Video frames from any container FFmpeg reads, by time: decoded in order, scaled (display aspect and
// rotation applied) to ARGB pixels for the side-by-side render.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ha2g::media {

class Container;

struct VideoStreamInfo {
  std::string codec;
  int stream = -1;               // the container's stream index
  int width = 0, height = 0;     // coded size
  int rotation = 0;              // 0, 90, 180, 270 (clockwise, from the display matrix)
  double display_aspect = 1.0;   // width / height as shown (sample aspect and rotation applied)
  double fps = 0;                // average frame rate (0 when the container does not say)
  double duration_s = -1;        // declared, -1 when unknown
  int out_width = 0, out_height = 0;
};

class VideoReader {
 public:
  // Opens the first real video stream of `path` (cover art is not video). Frames come out scaled to
  // `out_height` rows and the width that keeps the display aspect (even, at most `max_out_width`).
  // Error naming the file when it has no video stream or an unusable size.
  VideoReader(const std::string& path, int out_height, int max_out_width = 3840);
  VideoReader(std::unique_ptr<Container> c, int out_height, int max_out_width = 3840);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  const VideoStreamInfo& info() const { return info_; }
  // Positions before time `t` (seconds from the container's start): a seek to the key frame before it.
  void seek(double t);
  // The frame on screen at time `t`: the last one whose time is ≤ t (the first frame before it, the last
  // frame after the end). Times must not decrease between seeks. out_width × out_height pixels,
  // cairo's ARGB32 (native-endian 0xAARRGGBB). Error when no frame at all can be decoded.
  const uint32_t* frame_at(double t);
  int64_t frames_decoded() const { return decoded_; }

  struct Impl;

 private:
  void init(int out_height, int max_out_width);
  bool decode_next();  // into next_ / next_t_; false at the end
  void convert_next();
  std::unique_ptr<Container> c_;
  std::unique_ptr<Impl> impl_;
  VideoStreamInfo info_;
  std::vector<uint32_t> cur_, scaled_;
  bool have_cur_ = false, have_next_ = false, ended_ = false;
  double next_t_ = 0, last_t_ = 0;
  int64_t decoded_ = 0, corrupt_ = 0, packets_ = 0;
};

}  // namespace ha2g::media
