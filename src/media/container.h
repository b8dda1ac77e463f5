// Media containers through libavformat: an opened input (a file or bytes in memory) with its streams
// probed and validated, shared by the audio and video readers of media/.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

struct AVFormatContext;
struct AVStream;

namespace ha2g::media {

// What one stream of a container holds (for messages and `--audio-stream`).
struct StreamSummary {
  int index = 0;                 // the container's stream index
  std::string type;              // "audio", "video", "subtitle", "data", "attachment"
  std::string codec;             // "aac", "h264", ...
  int sample_rate = 0, channels = 0;
  int width = 0, height = 0;
  std::string language;          // from the stream's metadata, "" when absent
  bool is_default = false;       // the container marks it as the default of its type
  bool is_cover_art = false;     // an attached picture (mp3/m4a cover), not a video
  std::string describe() const;  // "aac 44100 Hz 2 ch (eng)"
};

// An opened, probed input. Error naming the file when it is missing, empty, a directory, not a media
// file FFmpeg recognises, or has more streams than any real file has.
class Container {
 public:
  static std::unique_ptr<Container> open(const std::string& path);
  static std::unique_ptr<Container> open_bytes(std::string bytes, const std::string& name);
  ~Container();
  Container(const Container&) = delete;
  Container& operator=(const Container&) = delete;

  const std::string& name() const { return name_; }
  AVFormatContext* fmt() const { return fmt_; }
  AVStream* stream(int index) const;
  const std::vector<StreamSummary>& streams() const { return streams_; }
  std::vector<int> audio_streams() const;  // container indices of the audio streams, in order
  std::vector<int> video_streams() const;  // of the real video streams (no cover art)
  std::string format_name() const;         // "mov,mp4,m4a,3gp,3g2,mj2", "matroska,webm", ...
  // "1 video stream (h264 320x240), 2 audio streams (aac 44100 Hz 2 ch, ...)"
  std::string describe_streams() const;
  // When a stream's first timestamp plays, in seconds from the container's start.
  double stream_start_s(int index) const;
  // The stream's duration the container declares (seconds), or -1 when it only estimates it.
  double declared_duration_s(int index) const;

  struct Io;

 private:
  Container() = default;
  void probe();
  std::string name_;
  AVFormatContext* fmt_ = nullptr;
  std::unique_ptr<Io> io_;
  std::vector<StreamSummary> streams_;
};

// FFmpeg's message for an error code.
std::string av_error_string(int code);

// Versions of the FFmpeg libraries in use: "libavformat 59.27.100, libavcodec 59.37.100, ...".
std::string ffmpeg_versions();

}  // namespace ha2g::media
