// Speech from any audio or video file: FFmpeg decoding as an AudioDecoder (audio/stream.h), the choice
// between it and libsndfile, and the one call the CLI and the pipeline use to read speech.
#pragma once
#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "audio/stream.h"

namespace ha2g::media {

enum class AudioBackend {
  kAuto,     // libsndfile for what soundfile read for librosa 0.8.1 (WAV, AIFF, FLAC, OGG Vorbis, ...),
             // FFmpeg for everything else (MP3, AAC/m4a, Opus, WebM, MP4, MKV, MOV, ...), as librosa did
  kSndfile,  // libsndfile only
  kFfmpeg,   // FFmpeg only
};
AudioBackend parse_audio_backend(const std::string& s, const std::string& where = "--audio-backend");
const char* audio_backend_name(AudioBackend b);

struct MediaAudioOptions {
  int stream = -1;  // which audio stream, 0-based among the file's audio streams; -1: the one ffmpeg picks
  AudioBackend backend = AudioBackend::kAuto;
  // librosa 0.8.1 read what soundfile could not through audioread, i.e. `ffmpeg -f s16le`: 16-bit PCM.
  // true reproduces that rounding (clip, round to 1/32768); false keeps the decoder's float samples.
  bool pcm16 = true;
};

// The FFmpeg source: demuxes `path`, decodes the chosen audio stream, converts to interleaved float32
// at the stream's own rate and channels. Error naming the file when it is not media, has no audio
// stream (the message lists what it has), the stream does not exist, the header breaks `limits`, the
// packets cannot be decoded, or the file ends before its header says (truncated).
std::unique_ptr<AudioDecoder> open_ffmpeg_audio(const std::string& path, const MediaAudioOptions& opt = {},
                                               const AudioLimits& limits = {});
// The same on an in-memory image (the fuzz target); `name` names it in errors.
std::unique_ptr<AudioDecoder> open_ffmpeg_audio_bytes(std::string bytes, const std::string& name,
                                                     const MediaAudioOptions& opt = {}, const AudioLimits& limits = {});
// By `opt.backend` (see AudioBackend::kAuto).
std::unique_ptr<AudioDecoder> open_media_audio(const std::string& path, const MediaAudioOptions& opt = {},
                                              const AudioLimits& limits = {});

// Everything needed to read speech from a file: which stream, how, which part, the limits, the rate.
struct AudioInput {
  std::string path;
  MediaAudioOptions media;
  AudioReadOptions read;  // limits, window (--start/--duration), resampler, target rate (16 kHz)
};

// librosa.load(path, sr=16000, mono=True, offset=, duration=) for any media file, streamed in blocks.
std::unique_ptr<AudioReader> open_audio_input(const AudioInput& in);
// All of it; `info` (optional) receives what was decoded. The reader's warnings (AudioStreamInfo::warnings)
// are printed to stderr as "warning: <file>: <text>".
std::vector<float> load_audio_input(const AudioInput& in, AudioStreamInfo* info = nullptr);
// What a reader read through (AudioStreamInfo::warnings), once, on stderr as "warning: <file>: <text>"
// (load_audio_input does it; callers that read an AudioReader themselves call it at the end).
void print_reader_warnings(const AudioInput& in, const AudioStreamInfo& info);

// The "audio" block of gestures.json: file, stream, window, backend, container, codec, native format.
nlohmann::json audio_input_json(const AudioInput& in, const AudioStreamInfo& info);

}  // namespace ha2g::media
