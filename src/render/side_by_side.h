// The published demo's layout: the source video (scaled, on the same clock) on the left, the generated
// skeleton on the right, the source's own audio, in one MP4.
#pragma once
#include <string>

#include "audio/stream.h"
#include "media/audio_input.h"
#include "render/draw.h"
#include "render/motion.h"
#include "render/video.h"

namespace ha2g {

// Where the motion's speech came from: the video, its audio stream and the start of the part used.
struct SideBySideSource {
  std::string video;        // empty: no side-by-side
  int audio_stream = -1;    // as `--audio-stream` (-1: the default one)
  double start_s = 0;       // the motion's frame 0 is this time of the source's audio
};

struct SideBySideOptions {
  int height = 480;          // both panels
  int skeleton_width = 640;  // the right panel; the left one is as wide as the video's aspect needs
  double fps = 0;            // output frame rate; 0: the source's (at most 60)
  std::string caption = "HA2G";
  DrawOptions draw;          // width/height are taken from the two fields above
  VideoOptions video;
  AudioLimits limits;
  bool progress = true;
};

struct SideBySideReport {
  int64_t frames = 0;
  double fps = 0, seconds = 0;
  int width = 0, height = 0, video_width = 0;
  bool audio = false;
};

// Renders `m` beside `src.video` into `out` (atomic). The output lasts as long as the motion; the video
// holds its last frame when it is shorter. The audio is the source's, at its own rate, from start_s
// (downmixed to mono); a video without audio gives a silent MP4. Error naming the file on any problem;
// nothing is left at `out` then.
SideBySideReport render_side_by_side(const std::string& out, const Motion& m, const SideBySideSource& src,
                                     const SideBySideOptions& opt = {});

}  // namespace ha2g
