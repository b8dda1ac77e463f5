// libFuzzer target: any byte string through the container reader — demuxing, the audio stream decoded
// under resource limits, the first video frames — must give samples/frames or ha2g::Error, never a crash,
// a hang or an unbounded allocation.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "../tests/media_maker.h"
#include "audio/stream.h"
#include "common/error.h"
#include "media/audio_input.h"
#include "media/container.h"
#include "media/video_input.h"
#include "seeds.h"

namespace {

std::vector<float> wave(int rate, int channels, double seconds) {
  std::vector<float> x(size_t(rate * seconds) * size_t(channels));
  for (size_t i = 0; i < x.size(); ++i) x[i] = 0.3f * float((i * 7919) % 200) / 200.0f - 0.15f;
  return x;
}

// Small real files of every kind the reader meets, written by the FFmpeg encoders (nothing copied).
ha2g::fuzz::Seeds make_seeds() {
  using ha2g::test::AudioTrack;
  using ha2g::test::VideoTrack;
  const std::string dir = std::filesystem::temp_directory_path() / ("ha2g_fuzz_media_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  AudioTrack aac{"aac", wave(8000, 1, 0.4), 8000, 1, 24000, "eng"};
  AudioTrack st{"aac", wave(16000, 2, 0.3), 16000, 2, 32000, ""};
  VideoTrack v;
  v.width = 32;
  v.height = 24;
  v.fps = 10;
  v.frames = 4;
  struct Spec {
    std::string name, format;
    std::vector<AudioTrack> audio;
    bool video, faststart;
  };
  const std::vector<Spec> specs = {
      {"a.m4a", "ipod", {aac}, false, false},
      {"a.mp3", "mp3", {{"libmp3lame", wave(8000, 1, 0.4), 8000, 1, 16000, ""}}, false, false},
      {"a.webm", "webm", {{"libopus", wave(16000, 1, 0.3), 16000, 1, 16000, ""}}, false, false},
      {"a.ogg", "ogg", {{"libvorbis", wave(8000, 1, 0.4), 8000, 1, 32000, ""}}, false, false},
      {"a.flac", "flac", {{"flac", wave(8000, 1, 0.2), 8000, 1, 0, ""}}, false, false},
      {"two.mkv", "matroska", {aac, st}, true, false},
      {"fast.mp4", "mp4", {aac}, true, true},
      {"a.mov", "mov", {st}, true, false},
      {"video_only.mp4", "mp4", {}, true, false},
      {"pcm.wav", "wav", {{"pcm_s16le", wave(8000, 2, 0.1), 8000, 2, 0, ""}}, false, false},
  };
  ha2g::fuzz::Seeds seeds;
  for (const Spec& s : specs) {
    const std::string p = dir + "/" + s.name;
    ha2g::test::write_media(p, s.format, s.audio, s.video ? &v : nullptr, s.faststart);
    std::ifstream in(p, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    seeds.push_back({s.name, bytes});
    if (s.name == "fast.mp4") seeds.push_back({"truncated.mp4", bytes.substr(0, bytes.size() / 2)});
  }
  std::filesystem::remove_all(dir);
  return seeds;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (std::getenv("HA2G_FUZZ_WRITE_SEEDS")) ha2g::fuzz::write_seeds_if_asked(make_seeds());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  ha2g::AudioLimits lim;  // realistic for speech, small enough for the fuzzer's memory limit
  lim.max_seconds = 60;
  lim.max_channels = 8;
  lim.max_sample_rate = 192000;
  try {
    ha2g::NativeReader r(ha2g::media::open_ffmpeg_audio_bytes(bytes, "fuzz.media", {}, lim), lim);
    std::vector<float> buf(4096 * 8);
    while (r.read(buf.data(), 4096) > 0) {
    }
  } catch (const ha2g::Error&) {
  }
  try {
    ha2g::media::VideoReader v(ha2g::media::Container::open_bytes(bytes, "fuzz.media"), 32, 64);
    for (int i = 0; i < 3; ++i) v.frame_at(0.1 * i);
  } catch (const ha2g::Error&) {
  }
  return 0;
}
